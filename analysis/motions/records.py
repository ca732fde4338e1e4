"""Ground-motion records: find one by name, read it from the common text formats.

A Record is ground acceleration in m/s^2 at a uniform time step. The reader detects the
layout from the file's content (formats/) and says which units and channel it read; what a
file states is never overridden (a --dt or --units that differs is refused), and a record is
checked before anything runs: at least two finite samples, dt > 0, a PGA a ground motion can
have. Every bad input raises InputError naming the file, the line where it makes sense, and
what was expected.
"""
from __future__ import annotations

import math
import numbers
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from .formats import canonical_units, numbered_lines, read_any

G_STANDARD = 9.80665  # m/s^2 per g, for unit conversion of records
# Above this a record is no ground motion (the largest recorded PGAs are about 4 g): a wrong
# unit or a misread layout, refused unless the user states the units and accepts it.
PLAUSIBLE_PGA_G = 10.0

PROJECT_RECORDS = Path(__file__).resolve().parents[2] / "records"

_TO_SI = {"g": G_STANDARD, "cm/s^2": 0.01, "m/s^2": 1.0}
_TRIM_TOLERANCE = 1e-9   # s: keeps the sample at exactly t = duration despite rounding
_CHANNEL_SPEC = re.compile(r"^(?P<spec>.+)#(?P<channel>\d+)$")  # "FILE#2": channel 2


@dataclass(frozen=True, eq=False)  # eq=False: == and hash over a numpy array make no sense
class Record:
    name: str            # e.g. file stem 'elcentro_1940_s00e'
    dt: float            # s
    acc: np.ndarray      # ground acceleration, m/s^2, read-only float64 1-D
    units: str           # the units assumed when reading: 'g', 'cm/s^2' or 'm/s^2'
    source: str          # path it was read from
    channel: str = ""    # the channel or column read, where the file holds several
    whole_pga: float | None = None  # m/s^2: the PGA before trimming; None: this is the whole

    def __post_init__(self):
        object.__setattr__(self, "dt", _require_positive("dt", self.dt, self.source))
        if self.units not in _TO_SI:
            raise InputError(f"units = {self.units!r} must be one of {', '.join(_TO_SI)}",
                             source=self.source)
        # A private copy, so making it read-only leaves the caller's array alone.
        acc = np.array(self.acc, dtype=np.float64)
        if acc.ndim != 1 or acc.size == 0:
            raise InputError(f"acc must be a non-empty 1-D array, got shape {acc.shape}",
                             source=self.source)
        bad = np.flatnonzero(~np.isfinite(acc))
        if bad.size:
            raise InputError(f"acc[{bad[0]}] = {float(acc[bad[0]])!r} is not finite",
                             source=self.source)
        acc.flags.writeable = False
        object.__setattr__(self, "acc", acc)

    @property
    def n(self) -> int:
        return self.acc.size

    @property
    def duration(self) -> float:
        return (self.n - 1) * self.dt

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.n) * self.dt

    @property
    def pga(self) -> float:
        """Peak ground acceleration max|a|, m/s^2."""
        return float(np.max(np.abs(self.acc)))

    @property
    def record_pga(self) -> float:
        """The whole record's PGA, m/s^2, trimmed or not."""
        return self.pga if self.whole_pga is None else self.whole_pga

    def scaled(self, factor: float) -> Record:
        factor = _require_positive("scale factor", factor, self.source)
        return replace(self, acc=self.acc * factor,
                       whole_pga=None if self.whole_pga is None else self.whole_pga * factor)

    def trimmed(self, duration: float) -> Record:
        """The samples with t <= duration; a duration past the end keeps the whole record."""
        duration = _require_positive("duration", duration, self.source)
        keep = int(np.count_nonzero(self.time <= duration + _TRIM_TOLERANCE))
        return replace(self, acc=self.acc[:keep], whole_pga=self.record_pga)


def load_record(spec: str, *, dt: float | None = None, units: str | None = None,
                scale: float = 1.0, duration: float | None = None, channel: int | None = None,
                accept_high_pga: bool = False) -> Record:
    """find_record + read_record, then scale and trim: what a run asks for.

    spec may end in '#N' to read channel (or column) N of the file.
    """
    spec, channel = split_channel(spec, channel)
    record = read_record(find_record(spec), dt=dt, units=units, channel=channel,
                         accept_high_pga=accept_high_pga).scaled(scale)
    return record if duration is None else record.trimmed(duration)


def split_channel(spec: str, channel: int | None = None) -> tuple[str, int | None]:
    """'FILE#2' -> ('FILE', 2); a channel given both ways must agree."""
    match = _CHANNEL_SPEC.match(spec)
    if match is None or Path(spec).expanduser().is_file():
        return spec, channel
    named = int(match["channel"])
    if channel is not None and channel != named:
        raise InputError(f"the record {spec!r} names channel {named} but channel {channel} is "
                         "asked for too; give one", source="record")
    if named < 1:
        raise InputError(f"channel {named} in {spec!r}: channels count from 1", source="record")
    return match["spec"], named


def find_record(spec: str) -> Path:
    """A path, or a record name looked up in STICKSLIP_RECORDS, then in the project's records/.

    Names match case-insensitively, with or without extension, in any subfolder
    ('nis090', 'NIS090.AT2', 'peer/NIS090').
    """
    path = Path(spec).expanduser()
    if path.is_file():
        return path
    env_folders = [Path(p).expanduser()
                   for p in os.environ.get("STICKSLIP_RECORDS", "").split(os.pathsep) if p]
    for folders in (env_folders, [PROJECT_RECORDS]):
        matches = sorted({m for folder in folders for m in _files_named(spec, folder)})
        if len(matches) > 1:
            raise InputError(f"record name {spec!r} is ambiguous, it matches "
                             f"{', '.join(map(str, matches))}; give the full file name or a path",
                             source="record")
        if matches:
            return matches[0]
    searched = ", ".join(str(f) if f.is_dir() else f"{f} (missing)"
                         for f in env_folders + [PROJECT_RECORDS])
    raise InputError(f"no record {spec!r}: it is not a file, and no record of that name is in "
                     f"{searched}; give a path, or set STICKSLIP_RECORDS to the folder holding "
                     f"it (several folders separated by {os.pathsep!r})", source="record")


def _files_named(spec: str, folder: Path) -> list[Path]:
    wanted = spec.replace("\\", "/").lower()
    found = []
    for path in folder.rglob("*"):
        rel = path.relative_to(folder)
        # Hidden files and the folder's own docs (README.md, PROVENANCE.md) are not records.
        if rel.suffix.lower() == ".md" or any(p.startswith(".") for p in rel.parts):
            continue
        names = {rel.name, rel.stem, rel.as_posix(), rel.with_suffix("").as_posix()}
        if wanted in {n.lower() for n in names} and path.is_file():
            found.append(path)
    return found


def read_record(path, *, dt: float | None = None, units: str | None = None,
                channel: int | None = None, accept_high_pga: bool = False) -> Record:
    """Read an acceleration record; dt and units supply what the file does not state.

    A dt or units that differ from what the file states are refused as a conflict. channel
    (from 1) picks a channel of a multi-channel file or a column of a table. A PGA above
    PLAUSIBLE_PGA_G is refused unless units are given and accept_high_pga is set.
    """
    path = Path(path)
    source = str(path)
    if channel is not None and not (isinstance(channel, int) and channel >= 1):
        raise InputError(f"channel = {channel!r} must be a whole number >= 1", source=source)
    found = read_any(numbered_lines(path), source, channel)
    if found.values.size < 2:
        raise InputError(("no acceleration values" if found.values.size == 0 else
                          "one acceleration value") + " found in the file; a record needs at "
                         "least two", source=source)
    given_units = units
    units = _resolve_units(found.units, units, source)
    name = path.stem if channel is None else f"{path.stem}#{channel}"  # channels of one file
    record = Record(name=name, dt=_resolve_dt(found.dt, dt, source),
                    acc=found.values * _TO_SI[units], units=units, source=source,
                    channel=found.channel)
    pga_g = record.pga / G_STANDARD
    if pga_g > PLAUSIBLE_PGA_G and not (accept_high_pga and given_units is not None):
        raise InputError(f"PGA {pga_g:.6g} g read as {found.layout} in {units}: above "
                         f"{PLAUSIBLE_PGA_G:g} g no ground motion goes, so the units or the "
                         "layout are wrong; if the signal really is that strong (a shake-table "
                         "test), state its units (--units) and pass "
                         "--accept-high-pga", source=source)
    return record


def _resolve_dt(stated: float | None, given: float | None, source: str) -> float:
    if given is None:
        if stated is None:
            raise InputError("no time step found in the file; pass --dt SECONDS (in a study, "
                             "dt in [records])", source=source)
        return _require_positive("time step stated in the file", stated, source)
    given = _require_positive("dt", given, source)
    if stated is not None and not math.isclose(given, stated, rel_tol=1e-6):
        raise InputError(f"dt = {given!r} conflicts with the time step {stated!r} s "
                         f"the file states", source=source)
    return given


def _resolve_units(stated: str | None, given: str | None, source: str) -> str:
    if given is None:
        if stated is None:
            raise InputError("no units found in the file; pass --units (g, cm/s^2 or m/s^2; in "
                             "a study, units in [records])", source=source)
        return stated
    given = canonical_units(given, source)
    if stated is not None and given != stated:
        raise InputError(f"units = {given!r} conflicts with the units {stated!r} the file "
                         "states", source=source)
    return given


def _require_positive(field: str, value, source: str) -> float:
    if not (isinstance(value, numbers.Real) and math.isfinite(value) and value > 0):
        raise InputError(f"{field} = {value!r} must be a finite number > 0", source=source)
    return float(value)
