"""What every record reader shares: the lines of a file, numbers in them, units, what was found.

A line is (its 1-based number, its text stripped). Fixed-width Fortran fields are right-justified,
so a stripped line is sliced into fields from its right end by the width the format states.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import InputError

Lines = list[tuple[int, str]]

# Accepted spellings (lower case) -> the canonical units a Record reports.
UNIT_SPELLINGS = {
    "g": "g",
    "cm/s^2": "cm/s^2", "cm/s2": "cm/s^2", "cm/sec2": "cm/s^2", "cm/sec^2": "cm/s^2",
    "cm/s/s": "cm/s^2", "cm/sec/sec": "cm/s^2", "gal": "cm/s^2",
    "m/s^2": "m/s^2", "m/s2": "m/s^2",
}
UNITS_HELP = "use g, cm/s^2 (also cm/s2, cm/sec2, cm/sec/sec, gal) or m/s^2 (also m/s2)"

NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
# A Fortran format of one line of values: "(8f10.5)", "(1E15.6)", "(5F15.6)".
FORTRAN_FORMAT = re.compile(r"\(\s*(?P<count>\d+)\s*[EFG](?P<width>\d+)\.\d+\s*\)", re.I)
# A sign right after a digit or point starts a new field (not an exponent's sign), for the
# one fixed layout that states no field width (the old CDMG Volume 2).
_SIGN_JOIN = re.compile(r"(?<=[\d.])(?=[-+])")


@dataclass
class Found:
    """What a format reader found in a file; None where the file does not say."""
    values: np.ndarray
    dt: float | None
    units: str | None
    channel: str = ""          # which channel or column was read, where there is a choice
    layout: str = ""           # the layout, as the README names it (for messages)


def numbered_lines(path: Path) -> Lines:
    """Every line, stripped, with its 1-based number (fixed layouts count blank lines too).

    utf-8-sig drops a byte-order mark; splitting on LF alone and stripping reads LF, CRLF
    and the CR CR LF of some PEER files.
    """
    try:
        text = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as e:
        raise InputError(f"cannot read the file: {e.strerror}", source=str(path)) from None
    return [(i, line.strip()) for i, line in enumerate(text.split("\n"), 1)]


def values(lines: Lines, source: str, *, width: int | None = None, count: int | None = None,
           signs_split: bool = False) -> np.ndarray:
    """The numbers on lines in order; with count, stop once count are read (a block ends there).

    width: fixed-width fields of that many characters; signs_split: fields that may run
    together at a sign, for a layout that states no width.
    """
    found = []
    for lineno, text in lines:
        if count is not None and len(found) >= count:
            break
        found.extend(numbers(lineno, tokens(text, width, signs_split), source))
    return np.array(found)


def tokens(text: str, width: int | None = None, signs_split: bool = False) -> list[str]:
    if width:
        return [text[max(end - width, 0):end] for end in range(len(text), 0, -width)][::-1]
    if signs_split:
        text = _SIGN_JOIN.sub(" ", text)
    return text.replace(",", " ").split()


def numbers(lineno: int, words: list[str], source: str) -> list[float]:
    found = []
    for word in words:
        try:
            value = float(word)
        except ValueError:
            raise InputError(f"line {lineno}: {word.strip()!r} is not a number",
                             source=source) from None
        if not math.isfinite(value):
            raise InputError(f"line {lineno}: {word.strip()!r} is not a finite number",
                             source=source)
        found.append(value)
    return found


def is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def field_width(text: str, lineno: int, source: str) -> int:
    """The field width of the Fortran format a header line states, e.g. 10 for '(8f10.5)'."""
    match = FORTRAN_FORMAT.search(text)
    if match is None:
        raise InputError(f"line {lineno}: {text!r} states no Fortran format such as (8f10.5), "
                         "so the values' field width is not known", source=source)
    return int(match["width"])


def check_count(found: np.ndarray, count: int, header_lineno: int, source: str) -> None:
    if found.size != count:
        raise InputError(f"line {header_lineno}: the header says {count} points but the file "
                         f"holds {found.size} values", source=source)


def canonical_units(units: str, source: str, field: str = "units") -> str:
    canonical = UNIT_SPELLINGS.get(str(units).strip().lower())
    if canonical is None:
        raise InputError(f"{field} = {units!r} is not known; {UNITS_HELP}", source=source)
    return canonical


def line_index(lines: Lines, phrase: str, source: str) -> int:
    for i, (_, text) in enumerate(lines):
        if phrase in text:
            return i
    raise InputError(f"no line with {phrase!r} in the header", source=source)


def one_channel(channel: int | None, layout: str, source: str) -> None:
    """A layout that holds one channel refuses a request for another."""
    if channel not in (None, 1):
        raise InputError(f"channel {channel} asked for, but a {layout} file holds one channel",
                         source=source)
