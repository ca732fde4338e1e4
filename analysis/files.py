"""Writing results: a file appears whole under its name or not at all.

Shared by every room that writes (runs, the study, the paper, the report, the Rerun log).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

import pandas as pd

from .errors import InputError


def check_folder(path) -> Path:
    """The path, once its folder is known to exist (checked before a long run, not after)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"cannot write: the folder {str(path.parent)!r} does not exist",
                         source=str(path))
    return path


def write_atomically(path, write: Callable[[Path], None]) -> None:
    """write(temporary path) in the target's folder, then rename onto the target.

    An interrupted run never leaves a half-written file under the target's name.
    """
    path = check_folder(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_csv(table: pd.DataFrame, path) -> None:
    write_atomically(path, lambda tmp: table.to_csv(tmp, index=False))
