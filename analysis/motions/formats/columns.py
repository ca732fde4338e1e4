"""Text columns: a series written any number a line, time and acceleration, a labelled table,
or a leading 'NPTS DT' line, after header lines of text.

A table is never read row by row as one series: it is read by its labels (the acceleration
column, or the one --channel names) or refused. Without labels, the values themselves say
whether the rows are a series cut into lines or a table of several quantities.
"""
from __future__ import annotations

import re

import numpy as np

from ...errors import InputError
from .text import NUM, UNIT_SPELLINGS, Found, Lines, is_number, numbers, one_channel, tokens

_UNIFORM_TOLERANCE = 1e-6  # of dt: printed time columns carry only a few decimals
# A time step stated in header text: "TIME INCREMENT IN DIGITIZATION = 0.02 SEC",
# "equal spacing of 0.02 sec", "dt = 0.01". A step in ms is converted.
_HEADER_DT = re.compile(
    rf"(?:\bdt\b|\btime\s+(?:increment|step|interval)\b|\bspacing\b)[^\d]{{0,40}}?"
    rf"(?P<dt>{NUM})\s*(?P<ms>ms\b|msec\b)?", re.I)
# Units stated in header text; longest spellings first so "gal" is not read as "g".
_UNIT_WORDS = "|".join(re.escape(s) for s in sorted(UNIT_SPELLINGS, key=len, reverse=True))
_HEADER_UNITS = re.compile(
    rf"\bunits?\s*(?:=|:|of|are)?\s*[(\[]?\s*(?P<u>{_UNIT_WORDS})(?![\w/^])", re.I)
_LABEL_UNITS = re.compile(rf"[(\[]\s*(?P<u>{_UNIT_WORDS})\s*[)\]]", re.I)  # "acc (g)", "Accel[g]"
_TIME_LABEL = re.compile(r"^(?:time|t)\b", re.I)
_ACC_LABEL = re.compile(r"acc", re.I)
_OTHER_LABEL = re.compile(r"vel|disp", re.I)   # velocity, displacement: never acceleration
_NPTS_DT = re.compile(rf"^(?P<npts>\d+)[\s,]+(?P<dt>{NUM})$")
# Judging a table from its values needs enough rows for the medians to settle (on white
# noise cut into 2-8 a line, 50 rows never gave a smoothness ratio under 0.57 nor a spread
# over 2.7 in 200 draws); the thresholds sit below and above those.
_JUDGED_ROWS, _SMOOTHER_DOWN, _UNEVEN_STEPS = 50, 0.5, 3.0


def read_columns(lines: Lines, source: str, channel: int | None) -> Found:
    """Header lines (text, '#' comments), then rows of numbers."""
    header, labels, rows = [], None, []
    for lineno, text in lines:
        words = tokens(text.split("#", 1)[0])
        if not words:
            header.append(text)
            labels = None if not rows else labels   # a comment between labels and data
        elif rows or all(is_number(w) for w in words):
            rows.append((lineno, text, numbers(lineno, words, source)))
        else:
            header.append(text)
            labels = (lineno, text)  # a text line just before the data labels its columns
    if not rows:
        return Found(np.array([]), None, None, layout="columns")
    npts_dt = _NPTS_DT.match(rows[0][1])
    if npts_dt and int(npts_dt["npts"]) >= 2 and 0 < float(npts_dt["dt"]) <= 1:
        return _after_npts_dt(rows, npts_dt, header, source, channel)
    return _rows(rows, labels, header, source, channel, stated_dt=_dt_in(header))


def _after_npts_dt(rows, match: re.Match, header: list[str], source: str,
                   channel: int | None) -> Found:
    """A first line 'NPTS DT' (DeepSoil, pystrata, eqsig): NPTS values, or NPTS time/value rows."""
    lineno, text, _ = rows[0]
    npts, dt = int(match["npts"]), float(match["dt"])
    rest = rows[1:]
    found = _rows(rest, None, header, source, channel, stated_dt=dt) if rest else None
    if found is None or found.values.size != npts:
        raise InputError(f"line {lineno}: {text!r} reads as an 'NPTS DT' line ({npts} points "
                         f"at {dt:g} s), but {sum(len(r) for _, _, r in rest)} values in "
                         f"{len(rest)} rows follow; correct the count, or remove the line if "
                         "it is data", source=source)
    return found


def _rows(rows, labels, header: list[str], source: str, channel: int | None,
          stated_dt: float | None) -> Found:
    widths = [len(row) for _, _, row in rows]
    width = widths[0]
    names = _label_names(labels[1], width) if labels else None
    if names and width >= 2 and set(widths) == {width}:
        return _table(rows, names, labels, header, source, channel, stated_dt)
    if labels and _TIME_LABEL.match(labels[1]):
        bad = next(i for i, w in enumerate(widths) if w != 2) if set(widths) != {2} else None
        if bad is not None:
            raise InputError(f"line {rows[bad][0]}: {widths[bad]} values, but the column labels "
                             f"{labels[1]!r} call for 2 (time, acceleration)", source=source)
        return _table(rows, ["time", labels[1]], labels, header, source, channel, stated_dt)
    full = np.array([row for _, _, row in rows if len(row) == width]) if width >= 2 else None
    if full is not None and set(widths[:-1]) == {width} and len(full) >= 2 \
            and np.all(np.diff(full[:, 0]) > 0):
        if width == 2 or channel is not None:  # unlabelled: an increasing first column is a time
            return _table(rows, ["time"] + [""] * (width - 1), None, header, source, channel,
                          stated_dt)
        raise InputError(f"line {rows[0][0]}: a table of {width} columns whose first always "
                         "increases, like a time, but no line of column labels before it; "
                         "choose the acceleration column with --channel N (or the record "
                         "FILE#N), or add a label line (e.g. 'time, acc (g), ...')", source=source)
    if full is not None and _looks_like_table(full):
        if channel is not None and set(widths) == {width}:
            return _table(rows, [""] * width, None, header, source, channel, stated_dt)
        raise InputError(f"line {rows[0][0]}: {width} values a line that read as a table of "
                         f"{width} quantities, not as one series cut into lines; choose the "
                         "acceleration column with --channel N (or the record FILE#N), add a "
                         "label line (e.g. 'acc (g), vel, disp'), or write the series one value "
                         "a line", source=source)
    one_channel(channel, "one-series", source)
    return Found(np.array([x for _, _, row in rows for x in row]), stated_dt, units_in(header),
                 layout="values in time order" + (f", {width} a line" if width > 1 else ""))


def _looks_like_table(full: np.ndarray) -> bool:
    """Rows of a series cut into lines step alike everywhere; a table's columns are each
    smoother down than across, and its steps from column to column differ."""
    if len(full) < _JUDGED_ROWS:
        return False
    series = full.ravel()
    across = np.abs(np.diff(series))
    down = np.median(np.abs(np.diff(full, axis=0)))
    position = np.arange(across.size) % full.shape[1]
    steps = [np.median(across[position == j]) for j in range(full.shape[1])]
    along = np.median(across)
    return bool(down < _SMOOTHER_DOWN * along
                or max(steps) > _UNEVEN_STEPS * max(min(steps), np.finfo(float).tiny))


def _label_names(text: str, width: int) -> list[str] | None:
    """The column labels of a label line, if it names exactly width columns."""
    for sep in (",", "\t", ";"):
        if sep in text:
            names = [n.strip() for n in text.split(sep)]
            return names if len(names) == width else None
    names = []
    for word in text.split():   # "Time (s)  Acc (g)": a bracketed unit belongs to its label
        if names and re.fullmatch(r"[(\[].*[)\]]", word):
            names[-1] += " " + word
        else:
            names.append(word)
    return names if len(names) == width else None


def _table(rows, names: list[str], labels, header: list[str], source: str,
           channel: int | None, stated_dt: float | None) -> Found:
    """The acceleration column of a labelled table (or the one channel names), with the time
    step of its time column if it has one."""
    where = f"line {labels[0]}: " if labels else ""
    listed = ", ".join(f"{i} {n!r}" for i, n in enumerate(names, 1))
    times = [i for i, n in enumerate(names) if _TIME_LABEL.match(n)]
    if channel is not None:
        if not 1 <= channel <= len(names):
            raise InputError(f"{where}channel {channel} asked for, but the table has "
                             f"{len(names)} columns ({listed})", source=source)
        chosen = channel - 1
    else:
        accs = [i for i, n in enumerate(names) if i not in times and not _OTHER_LABEL.search(n)
                and (_ACC_LABEL.search(n) or len(names) == 2)]
        if len(accs) != 1:
            raise InputError(f"{where}columns {listed}: which one is the acceleration is not "
                             "clear; choose it with --channel N (or the record FILE#N)",
                             source=source)
        chosen = accs[0]
    if chosen in times or _OTHER_LABEL.search(names[chosen]):
        raise InputError(f"{where}column {chosen + 1} {names[chosen]!r} is not an acceleration "
                         f"(columns {listed})", source=source)
    if len(times) > 1:
        raise InputError(f"{where}two time columns ({listed})", source=source)
    acc = np.array([row[chosen] for _, _, row in rows])
    dt = _time_step(rows, times[0], stated_dt, source) if times else stated_dt
    units = units_in([names[chosen]]) or units_in([h for h in header
                                                      if not labels or h != labels[1]])
    column = f"column {chosen + 1} of {len(names)}" + (f" {names[chosen]!r}" if names[chosen]
                                                       else "")
    return Found(acc, dt, units, channel=column if len(names) > 2 or channel else "",
                 layout="labelled table" if labels else "time and acceleration")


def _time_step(rows, column: int, stated: float | None, source: str) -> float:
    """The step of a uniform time column (and the one the header states, if they agree)."""
    if len(rows) < 2:
        raise InputError(f"line {rows[0][0]}: one row of time and acceleration gives no time "
                         "step", source=source)
    times = [row[column] for _, _, row in rows]
    dt = (times[-1] - times[0]) / (len(times) - 1)
    if not dt > 0:
        raise InputError(f"line {rows[-1][0]}: time {times[-1]!r} is not after the first time "
                         f"{times[0]!r}; the time column must increase", source=source)
    uneven = np.flatnonzero(np.abs(np.diff(times) - dt) > _UNIFORM_TOLERANCE * dt)
    if uneven.size:
        i = int(uneven[0]) + 1
        raise InputError(f"line {rows[i][0]}: time {times[i]!r} after {times[i - 1]!r} breaks "
                         f"the uniform time step {dt:.6g} s", source=source)
    if stated is not None and abs(stated - dt) > _UNIFORM_TOLERANCE * dt:
        raise InputError(f"the time column steps {dt:.6g} s but the header states {stated!r} s",
                         source=source)
    return dt


def _dt_in(header: list[str]) -> float | None:
    for line in header:
        if match := _HEADER_DT.search(line):
            return float(match["dt"]) / (1000.0 if match["ms"] else 1.0)
    return None


def units_in(header: list[str]) -> str | None:
    for line in header:
        for pattern in (_HEADER_UNITS, _LABEL_UNITS):
            if match := pattern.search(line):
                return UNIT_SPELLINGS[match["u"].lower()]
    return None
