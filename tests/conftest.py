"""Shared fixtures: Taichi started once per session, the real El Centro record."""
import os
from pathlib import Path

import pytest

ELCENTRO = "elcentro_1940_s00e.dat"  # the paper's El Centro 1940 S00E (0.02 s, cm/s^2)


@pytest.fixture(scope="session", autouse=True)
def taichi():
    """ti.init once: each further init would drop the compiled kernels."""
    from kernels.engine import ensure_taichi
    ensure_taichi()


@pytest.fixture(scope="session")
def elcentro() -> Path:
    """The path of the El Centro record, found through STICKSLIP_RECORDS."""
    folders = [Path(p) for p in os.environ.get("STICKSLIP_RECORDS", "").split(os.pathsep) if p]
    if not folders:
        pytest.skip("STICKSLIP_RECORDS is not set; set it to the shared/records folder "
                    "to run the tests that use the El Centro record")
    for folder in folders:
        if (folder / ELCENTRO).is_file():
            return folder / ELCENTRO
    pytest.skip(f"{ELCENTRO} is not in STICKSLIP_RECORDS ({os.pathsep.join(map(str, folders))})")
