"""Writing results: a file appears whole under its name or not at all.

Shared by every room that writes (runs, the study, the paper, the report, the Rerun log).
"""
from __future__ import annotations

import os
import secrets
from pathlib import Path
from typing import Callable, Iterable

import pandas as pd

from .errors import InputError

TMP_SUFFIX = ".tmp"  # .<name>.<random>.tmp: a write in flight, or torn by a crash


def check_folder(path, source: str | None = None) -> Path:
    """The path, once its folder is known to exist and the path is no folder itself (checked
    before a long run, not after)."""
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"cannot write: the folder {str(path.parent)!r} does not exist",
                         source=source or str(path))
    if path.is_dir():
        raise InputError(f"{str(path)!r} is a folder; give a file name", source=source or str(path))
    return path


def check_not_inputs(outputs: dict[str, str | None], inputs: Iterable) -> None:
    """Refuse an output that is one of the inputs (or a file the run writes itself), or
    another output: it would be overwritten. outputs: flag -> path (None: not given)."""
    inputs = [Path(p) for p in inputs if p is not None]
    seen: dict[Path, str] = {}
    for flag, out in outputs.items():
        if out is None:
            continue
        target = Path(out).resolve()
        for p in inputs:
            if p.resolve() == target:
                raise InputError(f"{out} is an input of this run; writing it would destroy it: "
                                 "give another file", source=flag)
        if target in seen:
            raise InputError(f"{out} is also {seen[target]}; give each output its own file",
                             source=flag)
        seen[target] = flag


def _temporary(path: Path) -> Path:
    """A new empty file beside path, .<name>.<random>.tmp, made as open() makes a file: mode
    0666 less the umask (tempfile.mkstemp would make it 0600)."""
    while True:
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}{TMP_SUFFIX}")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            return tmp
        except FileExistsError:
            continue


def write_atomically(path, write: Callable[[Path], None]) -> None:
    """write(temporary path) in the target's folder, then rename onto the target.

    An interrupted run never leaves a half-written file under the target's name. The file
    gets the mode a plain open() would give it (0666 less the umask), and an error names the
    target, not the temporary file.
    """
    path = check_folder(path)
    try:
        tmp = _temporary(path)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def remove_stale(folder: Path, names: Iterable[str]) -> None:
    """Remove the temporary files of writes that a crash or a kill tore (ours by their
    names: .<name>.<random>.tmp)."""
    for name in names:
        for tmp in folder.glob(f".{name}.*{TMP_SUFFIX}"):
            tmp.unlink(missing_ok=True)


def write_csv(table: pd.DataFrame, path) -> None:
    write_atomically(path, lambda tmp: table.to_csv(tmp, index=False))
