"""Layouts with a header of their own before the values: PEER NGA .AT2 and ESM ASCII."""
from __future__ import annotations

import re

from ...errors import InputError
from .columns import units_in
from .text import NUM, Found, Lines, canonical_units, check_count, one_channel, values

# Line 4 of a PEER file: NGA-West2 "NPTS=  5372, DT=   .0100 SEC," and legacy
# "NPTS=  4000, DT= .01000 SEC"; NGA-2005 "4096    0.0100    NPTS, DT".
PEER_NPTS_DT = (
    re.compile(rf"NPTS\s*=\s*(?P<npts>\d+)\s*,\s*DT\s*=\s*(?P<dt>{NUM})", re.I),
    re.compile(rf"^(?P<npts>\d+)\s+(?P<dt>{NUM})\s+NPTS\s*,\s*DT\b", re.I),
)
_NOT_ACCELERATION = re.compile(r"\b(?:VELOCITY|DISPLACEMENT)\b", re.I)
# ESM ASCII (the European strong-motion database): "KEY: value" lines, then one value a line.
ESM_FIRST = re.compile(r"^EVENT_NAME:")
_ESM_KEY = re.compile(r"^(?P<key>[A-Z][A-Z0-9_/^]*):\s*(?P<value>.*)$")


def read_peer(lines: Lines, npts_line: int, match: re.Match, source: str,
              channel: int | None) -> Found:
    """PEER .AT2: text lines, then the NPTS/DT line, then the values in the units stated
    ('UNITS OF G'). A header that calls the series a velocity or displacement is refused."""
    one_channel(channel, "PEER", source)
    header = lines[:npts_line + 1]
    if not any("ACCELERATION" in text.upper() for _, text in header):
        for lineno, text in header:
            if _NOT_ACCELERATION.search(text):
                raise InputError(f"line {lineno}: {text!r}: not an acceleration record (PEER "
                                 ".VT2/.DT2 files hold velocity/displacement; use the .AT2 file)",
                                 source=source)
    found = values(lines[npts_line + 1:], source)
    check_count(found, int(match["npts"]), lines[npts_line][0], source)
    return Found(found, float(match["dt"]), units_in([text for _, text in header]),
                 layout="PEER NGA")


def read_esm(lines: Lines, source: str, channel: int | None) -> Found:
    """ESM ASCII: DATA_TYPE, NDATA, SAMPLING_INTERVAL_S and UNITS in the header."""
    one_channel(channel, "ESM", source)
    keys, start = {}, len(lines)
    for i, (lineno, text) in enumerate(lines):
        if match := _ESM_KEY.match(text):
            keys[match["key"]] = (lineno, match["value"].strip())
        elif text:
            start = i
            break
    for key in ("DATA_TYPE", "NDATA", "SAMPLING_INTERVAL_S", "UNITS"):
        if key not in keys:
            raise InputError(f"no {key}: line in this ESM header", source=source)
    kind_lineno, kind = keys["DATA_TYPE"]
    if "ACCELERATION" not in kind.upper():
        raise InputError(f"line {kind_lineno}: DATA_TYPE: {kind}: not an acceleration record",
                         source=source)
    npts_lineno, npts = keys["NDATA"]
    found = values(lines[start:], source)
    check_count(found, int(npts), npts_lineno, source)
    units_lineno, units = keys["UNITS"]
    return Found(found, float(keys["SAMPLING_INTERVAL_S"][1]),
                 canonical_units(units, source, field=f"line {units_lineno}: UNITS"),
                 layout="ESM ASCII")
