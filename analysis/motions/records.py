"""Ground-motion records: find one by name, read it from the common text formats.

A Record is ground acceleration in m/s^2 at a uniform time step. The reader detects the
format from the file's content and says which units it assumed. Every bad input raises
InputError naming the file, the line where it makes sense, and the offending value.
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

G_STANDARD = 9.80665  # m/s^2 per g, for unit conversion of records

PROJECT_RECORDS = Path(__file__).resolve().parents[2] / "records"

# Accepted spellings (lower case) -> the canonical units a Record reports.
_UNIT_SPELLINGS = {
    "g": "g",
    "cm/s^2": "cm/s^2", "cm/s2": "cm/s^2", "cm/sec2": "cm/s^2", "gal": "cm/s^2",
    "m/s^2": "m/s^2", "m/s2": "m/s^2",
}
_TO_SI = {"g": G_STANDARD, "cm/s^2": 0.01, "m/s^2": 1.0}

_TRIM_TOLERANCE = 1e-9   # s: keeps the sample at exactly t = duration despite rounding
_UNIFORM_TOLERANCE = 1e-6  # of dt: printed time columns carry only a few decimals

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
# Line 4 of a PEER file: NGA-West2 "NPTS=  5372, DT=   .0100 SEC," and legacy
# "NPTS=  4000, DT= .01000 SEC"; NGA-2005 "4096    0.0100    NPTS, DT".
_PEER_NPTS_DT = (
    re.compile(rf"NPTS\s*=\s*(?P<npts>\d+)\s*,\s*DT\s*=\s*(?P<dt>{_NUM})", re.I),
    re.compile(rf"^(?P<npts>\d+)\s+(?P<dt>{_NUM})\s+NPTS\s*,\s*DT\b", re.I),
)
# CESMD Volume 2, a channel's acceleration block:
# "10100 points of accel data equally spaced at 0.010 sec, in cm/sec2. (8f10.5)"
_CESMD_ACCEL = re.compile(
    rf"^(?P<npts>\d+)\s+points of accel data equally spaced at\s+(?P<dt>{_NUM})\s*sec,"
    rf"\s*in\s+(?P<units>[\w/^]+)", re.I)
# COSMOS count line: "42000 acceleration pts, approx  210 secs, units=cm/sec2(04),Format=..."
_COSMOS_COUNT = re.compile(
    r"^(?P<npts>\d+)\s+(?P<kind>\w+)\s+pts\b.*?units\s*=\s*(?P<units>[\w/^]+)", re.I)
_SMC_MISSING = 1.7e38  # SMC's "no value" real
_KNET_RATE = re.compile(rf"^Sampling Freq\(Hz\)\s+(?P<hz>{_NUM})\s*Hz", re.I)
_KNET_SCALE = re.compile(
    rf"^Scale Factor\s+(?P<gal>{_NUM})\s*\(gal\)\s*/\s*(?P<counts>{_NUM})", re.I)
# A sign right after a digit or point starts a new fixed-width field (not an exponent's sign).
_FORTRAN_JOIN = re.compile(r"(?<=[\d.])(?=[-+])")
# A time step stated in header text: "TIME INCREMENT IN DIGITIZATION = 0.02 SEC",
# "equal spacing of 0.02 sec", "dt = 0.01". A step in ms is converted.
_HEADER_DT = re.compile(
    rf"(?:\bdt\b|\btime\s+(?:increment|step|interval)\b|\bspacing\b)[^\d]{{0,40}}?"
    rf"(?P<dt>{_NUM})\s*(?P<ms>ms\b|msec\b)?", re.I)
# Units stated in header text; longest spellings first so "gal" is not read as "g".
_UNIT_WORDS = "|".join(re.escape(s) for s in sorted(_UNIT_SPELLINGS, key=len, reverse=True))
_HEADER_UNITS = (
    re.compile(rf"\bunits?\s*(?:=|:|of|are)?\s*[(\[]?\s*(?P<u>{_UNIT_WORDS})(?![\w/^])", re.I),
    # Column labels: "acc (g)", "Accel[g]".
    re.compile(rf"[(\[]\s*(?P<u>{_UNIT_WORDS})\s*[)\]]", re.I),
)
# A column-label row naming a time column first: "Time[s] Accel[g]", "time,acc (g)".
_TIME_LABEL = re.compile(r"(?:time|t)\b[^=:]*$", re.I)


@dataclass(frozen=True, eq=False)  # eq=False: == and hash over a numpy array make no sense
class Record:
    name: str            # e.g. file stem 'elcentro_1940_s00e'
    dt: float            # s
    acc: np.ndarray      # ground acceleration, m/s^2, read-only float64 1-D
    units: str           # the units assumed when reading: 'g', 'cm/s^2' or 'm/s^2'
    source: str          # path it was read from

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

    def scaled(self, factor: float) -> Record:
        return replace(self, acc=self.acc * _require_positive("scale factor", factor, self.source))

    def trimmed(self, duration: float) -> Record:
        """The samples with t <= duration; a duration past the end keeps the whole record."""
        duration = _require_positive("duration", duration, self.source)
        keep = int(np.count_nonzero(self.time <= duration + _TRIM_TOLERANCE))
        return replace(self, acc=self.acc[:keep])


def load_record(spec: str, *, dt: float | None = None, units: str | None = None,
                scale: float = 1.0, duration: float | None = None) -> Record:
    """find_record + read_record, then scale and trim: what a run asks for."""
    record = read_record(find_record(spec), dt=dt, units=units).scaled(scale)
    return record if duration is None else record.trimmed(duration)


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


@dataclass
class _Found:
    """What a format reader found in a file; None where the file does not say."""
    values: np.ndarray
    dt: float | None
    units: str | None


def read_record(path, *, dt: float | None = None, units: str | None = None) -> Record:
    """Read an acceleration record; dt and units supply or override what the file states.

    A dt that differs from the one the file states is refused as a conflict.
    """
    path = Path(path)
    source = str(path)
    found = _read_any(_numbered_lines(path), source)
    if found.values.size == 0:
        raise InputError("no acceleration values found in the file", source=source)
    units = _resolve_units(found.units, units, source)
    return Record(name=path.stem, dt=_resolve_dt(found.dt, dt, source),
                  acc=found.values * _TO_SI[units], units=units, source=source)


def _numbered_lines(path: Path) -> list[tuple[int, str]]:
    """Every line, stripped, with its 1-based number (fixed layouts count blank lines too).

    Splitting on LF alone and stripping reads LF, CRLF and the CR CR LF of some PEER files.
    """
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise InputError(f"cannot read the file: {e.strerror}", source=str(path)) from None
    return [(i, line.strip()) for i, line in enumerate(text.split("\n"), 1)]


def _read_any(lines: list[tuple[int, str]], source: str) -> _Found:
    """Pick the format from the content: first-line signatures, the PEER NPTS line, else columns."""
    text_lines = [(lineno, text) for lineno, text in lines if text]
    first = text_lines[0][1] if text_lines else ""
    for signature, format_name, reader in _SIGNATURES:
        if signature.search(first):
            try:
                return reader(lines, source)
            except IndexError:  # a fixed layout ran past the end of the file
                raise InputError(f"the file ends inside its {format_name} header",
                                 source=source) from None
    for i, (_, text) in enumerate(text_lines[:4]):
        for pattern in _PEER_NPTS_DT:
            if match := pattern.search(text):
                return _read_peer(text_lines, i, match, source)
    return _read_columns(text_lines, source)


def _read_peer(lines, npts_line: int, match: re.Match, source: str) -> _Found:
    """PEER .AT2: text lines, then the NPTS/DT line, then the values in g."""
    kind_lineno, kind = lines[max(npts_line - 1, 0)]  # "ACCELERATION TIME SERIES IN UNITS OF G"
    if "ACCELERATION" not in kind.upper():
        raise InputError(f"line {kind_lineno}: {kind!r}: not an acceleration record "
                         f"(PEER .VT2/.DT2 files hold velocity/displacement; use the .AT2 file)",
                         source=source)
    values = _values(lines[npts_line + 1:], source)
    _check_count(values, int(match["npts"]), lines[npts_line][0], source)
    header = [text for _, text in lines[:npts_line + 1]]
    return _Found(values, float(match["dt"]), _units_in(header))


def _read_cesmd(lines, source: str) -> _Found:
    """CESMD/CSMIP Volume 2: per channel a header, then accel, veloc and displ blocks.

    A file may hold several channels; the first channel's acceleration is read.
    """
    for i, (lineno, text) in enumerate(lines):
        if match := _CESMD_ACCEL.match(text):
            npts = int(match["npts"])
            values = _values(lines[i + 1:], source, fortran=True, count=npts)
            _check_count(values, npts, lineno, source)
            units = _canonical_units(match["units"], source, field=f"line {lineno}: units")
            return _Found(values, float(match["dt"]), units)
    raise InputError("no 'points of accel data' line in this CESMD Volume 2 file", source=source)


def _read_cosmos(lines, source: str) -> _Found:
    """COSMOS (V2c): text lines, integer and real headers, comment lines, a count line, values.

    The time step is real header #62, in ms (real #34 holds an unrelated 0.02).
    """
    reals_at = _line_index(lines, "Real-header values follow", source)
    comments_at = _line_index(lines, "Comment line(s) follow", source)
    reals = _values(lines[reals_at + 1:comments_at], source, fortran=True)
    count_at = comments_at + 1 + int(lines[comments_at][1].split()[0])
    count_lineno, count_line = lines[count_at]  # "42000 acceleration pts, ..., units=cm/sec2(04)"
    match = _COSMOS_COUNT.match(count_line)
    if match is None or match["kind"].lower() != "acceleration":
        raise InputError(f"line {count_lineno}: {count_line!r}: not an acceleration record",
                         source=source)
    npts = int(match["npts"])
    values = _values(lines[count_at + 1:], source, fortran=True, count=npts)
    _check_count(values, npts, count_lineno, source)
    units = _canonical_units(match["units"], source, field=f"line {count_lineno}: units")
    return _Found(values, float(reals[61]) / 1000.0, units)


def _read_smc(lines, source: str) -> _Found:
    """USGS SMC: 11 text lines, 48 integers (8 a line), 50 reals (5 a line), comment lines,
    then cm/s^2 values whose 8E10.4 fields may run together.

    Integer #16 counts the comment lines, integer #17 the points; real #2 is samples/s.
    """
    integers = _values(lines[11:17], source, fortran=True)
    reals = _values(lines[17:27], source, fortran=True)
    rate = float(reals[1])
    if rate >= _SMC_MISSING:
        raise InputError("real header #2 (samples per second) is missing; pass --dt", source=source)
    npts = int(integers[16])
    values = _values(lines[27 + int(integers[15]):], source, fortran=True, count=npts)
    _check_count(values, npts, lines[13][0], source)  # integer #17 is on the third integer line
    return _Found(values, 1.0 / rate, "cm/s^2")


def _read_knet(lines, source: str) -> _Found:
    """NIED K-NET/KiK-net ASCII: 17 header lines, then integer counts.

    gal = counts x scale factor, less the mean (the counts carry the recorder's offset).
    """
    header = [text for _, text in lines[:17]]
    rate = float(_header_field(header, _KNET_RATE, "Sampling Freq(Hz)", source)["hz"])
    scale = _header_field(header, _KNET_SCALE, "Scale Factor", source)
    gal = _values(lines[17:], source) * (float(scale["gal"]) / float(scale["counts"]))
    return _Found(gal - gal.mean() if gal.size else gal, 1.0 / rate, "cm/s^2")


# First-line signatures of the fixed-layout formats, checked before PEER and columns.
_SIGNATURES = (
    (re.compile(r"\(Format v[\d.]+ with \d+ text lines\)", re.I), "COSMOS", _read_cosmos),
    (re.compile(r"^Corrected accelerogram\b", re.I), "CESMD Volume 2", _read_cesmd),
    (re.compile(r"^\d\s+(?:UN)?CORRECTED ACCELEROGRAM\b", re.I), "USGS SMC", _read_smc),
    (re.compile(r"^Origin Time\b"), "K-NET/KiK-net", _read_knet),
)


def _line_index(lines, phrase: str, source: str) -> int:
    for i, (_, text) in enumerate(lines):
        if phrase in text:
            return i
    raise InputError(f"no line with {phrase!r} in the header", source=source)


def _header_field(header: list[str], pattern: re.Pattern, field: str, source: str) -> re.Match:
    for text in header:
        if match := pattern.match(text):
            return match
    raise InputError(f"no readable {field!r} line in the header", source=source)


def _read_columns(lines, source: str) -> _Found:
    """Text columns after optional header lines, comma- or whitespace-separated.

    Header lines are '#' comments and the text lines before the first line that starts
    with a number. Two columns whose first is a time (labelled so, or increasing) are
    time and acceleration; anything else is acceleration values in time order, row by row.
    """
    header, labels, rows = [], None, []
    for lineno, text in lines:
        tokens = _tokens(text.split("#", 1)[0])
        if not rows and (not tokens or not _is_number(tokens[0])):
            header.append(text)
            labels = text if tokens else None  # a text line just before the data labels its columns
        elif tokens:
            rows.append((lineno, _numbers(lineno, tokens, source)))
        else:
            header.append(text)  # a comment after the data, e.g. "#*** End Data ***"
    if _is_time_series(rows, labels, source):
        values, dt = _time_and_values(rows, source)
    else:
        values, dt = np.array([x for _, row in rows for x in row]), _dt_in(header)
    return _Found(values, dt, _units_in(header))


def _is_time_series(rows, labels: str | None, source: str) -> bool:
    if labels is not None and _TIME_LABEL.match(labels):
        for lineno, row in rows:
            if len(row) != 2:
                raise InputError(f"line {lineno}: {len(row)} values, but the column labels "
                                 f"{labels!r} call for 2 (time, acceleration)", source=source)
        return True
    # Unlabelled: a first column that always increases is a time, never an acceleration.
    return (len(rows) >= 2 and all(len(row) == 2 for _, row in rows)
            and bool(np.all(np.diff([row[0] for _, row in rows]) > 0)))


def _time_and_values(rows, source: str) -> tuple[np.ndarray, float]:
    """The acceleration column and the time step of the (uniform) time column."""
    if len(rows) < 2:
        raise InputError(f"line {rows[0][0]}: one row of time and acceleration gives no time step"
                         if rows else "no acceleration values found in the file", source=source)
    times = [row[0] for _, row in rows]
    dt = (times[-1] - times[0]) / (len(times) - 1)
    if not dt > 0:
        raise InputError(f"line {rows[-1][0]}: time {times[-1]!r} is not after the first time "
                         f"{times[0]!r}; the time column must increase", source=source)
    uneven = np.flatnonzero(np.abs(np.diff(times) - dt) > _UNIFORM_TOLERANCE * dt)
    if uneven.size:
        i = int(uneven[0]) + 1
        raise InputError(f"line {rows[i][0]}: time {times[i]!r} after {times[i - 1]!r} breaks the "
                         f"uniform time step {dt:.6g} s", source=source)
    return np.array([row[1] for _, row in rows]), dt


def _values(lines, source: str, *, fortran: bool = False, count: int | None = None) -> np.ndarray:
    """The numbers on lines in order; with count, stop once count are read (a block ends there)."""
    values = []
    for lineno, text in lines:
        if count is not None and len(values) >= count:
            break
        values.extend(_numbers(lineno, _tokens(text, fortran), source))
    return np.array(values)


def _check_count(values: np.ndarray, count: int, header_lineno: int, source: str) -> None:
    if values.size != count:
        raise InputError(f"line {header_lineno}: the header says {count} points but the file "
                         f"holds {values.size} values", source=source)


def _tokens(text: str, fortran: bool = False) -> list[str]:
    if fortran:  # fixed-width fields run together: "2.3489E-2-1.6646E-2", "-0.0142-0.0143"
        text = _FORTRAN_JOIN.sub(" ", text)
    return text.replace(",", " ").split()


def _numbers(lineno: int, tokens: list[str], source: str) -> list[float]:
    values = []
    for token in tokens:
        try:
            value = float(token)
        except ValueError:
            raise InputError(f"line {lineno}: {token!r} is not a number", source=source) from None
        if not math.isfinite(value):
            raise InputError(f"line {lineno}: {token!r} is not a finite number", source=source)
        values.append(value)
    return values


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _dt_in(header: list[str]) -> float | None:
    for line in header:
        if match := _HEADER_DT.search(line):
            return float(match["dt"]) / (1000.0 if match["ms"] else 1.0)
    return None


def _units_in(header: list[str]) -> str | None:
    for line in header:
        for pattern in _HEADER_UNITS:
            if match := pattern.search(line):
                return _UNIT_SPELLINGS[match["u"].lower()]
    return None


def _resolve_dt(stated: float | None, given: float | None, source: str) -> float:
    if given is None:
        if stated is None:
            raise InputError("no time step found in the file; pass --dt SECONDS", source=source)
        return _require_positive("time step stated in the file", stated, source)
    given = _require_positive("dt", given, source)
    if stated is not None and not math.isclose(given, stated, rel_tol=_UNIFORM_TOLERANCE):
        raise InputError(f"dt = {given!r} conflicts with the time step {stated!r} s "
                         f"the file states", source=source)
    return given


def _resolve_units(stated: str | None, given: str | None, source: str) -> str:
    if given is not None:
        return _canonical_units(given, source)
    if stated is None:
        raise InputError("no units found in the file; pass --units (g, cm/s^2 or m/s^2)",
                         source=source)
    return stated


def _canonical_units(units: str, source: str, field: str = "units") -> str:
    canonical = _UNIT_SPELLINGS.get(str(units).strip().lower())
    if canonical is None:
        raise InputError(f"{field} = {units!r} is not known; use g, cm/s^2 (also cm/s2, cm/sec2, "
                         f"gal) or m/s^2 (also m/s2)", source=source)
    return canonical


def _require_positive(field: str, value, source: str) -> float:
    if not (isinstance(value, numbers.Real) and math.isfinite(value) and value > 0):
        raise InputError(f"{field} = {value!r} must be a finite number > 0", source=source)
    return float(value)
