"""Fixed layouts of strong-motion agencies: CESMD/CDMG Volume 2, COSMOS, USGS SMC, K-NET,
GeoNet. Each is told apart by its first line, reads its values by the field width its format
states, and checks the point count its header gives.
"""
from __future__ import annotations

import re

from ...errors import InputError
from .text import (NUM, Found, Lines, canonical_units, check_count, field_width, line_index,
                   one_channel, values)

# CESMD Volume 2, a channel's acceleration block, and the old CDMG one:
# "10100 points of accel data equally spaced at 0.010 sec, in cm/sec2. (8f10.5)"
# "3251 POINTS OF ACCEL DATA EQUALLY SPACED AT .020 SEC. (UNITS: CM/SEC/SEC)"
_CESMD_ACCEL = re.compile(
    rf"^(?P<npts>\d+)\s+points of accel data equally spaced at\s+(?P<dt>{NUM})\s*sec[.,]?"
    rf"\s*(?:in\s+(?P<units>[\w/^]+)|\(\s*units\s*:\s*(?P<old>[\w/^]+)\s*\))", re.I)
_CESMD_CHANNEL = re.compile(r"\bChan\s+\d+\s*:\s*\S+(?:\s\S+)*?(?=\s{2,}|$)")
_COSMOS_FIRST = re.compile(r"\(Format v[\d.]+ with \d+ text lines\)", re.I)
# COSMOS count line: "42000 acceleration pts, approx  210 secs, units=cm/sec2(04),Format=..."
_COSMOS_COUNT = re.compile(
    r"^(?P<npts>\d+)\s+(?P<kind>\w+)\s+pts\b.*?units\s*=\s*(?P<units>[\w/^]+)", re.I)
_SMC_MISSING = 1.7e38  # SMC's "no value" real
_SMC_INTEGERS, _SMC_REALS, _SMC_VALUES = 10, 15, 10  # field widths: 8I10, 5E15.7, 8E10.4
_KNET_RATE = re.compile(rf"^Sampling Freq\(Hz\)\s+(?P<hz>{NUM})\s*Hz", re.I)
_KNET_SCALE = re.compile(
    rf"^Scale Factor\s+(?P<gal>{NUM})\s*\(gal\)\s*/\s*(?P<counts>{NUM})", re.I)
# GeoNet V1A/V2A (GNS Science): per channel 16 text lines, 10 lines of 10 header numbers,
# then mm/s^2 in fields of 8, 10 a line (acceleration; V2A also velocity and displacement).
_GEONET_TEXT, _GEONET_HEADER, _GEONET_WIDTH, _GEONET_PER_LINE = 16, 10, 8, 10


def _chosen(channels: int, channel: int | None, layout: str, source: str) -> tuple[int, str]:
    """The 0-based index of the chosen channel (1 by default) of a file of several, and its name."""
    chosen = channel or 1
    if not 1 <= chosen <= channels:
        raise InputError(f"channel {chosen} asked for, but this {layout} file holds "
                         f"{channels} channel(s)", source=source)
    return chosen - 1, f"channel {chosen} of {channels}" if channels > 1 else ""


def read_cesmd(lines: Lines, source: str, channel: int | None) -> Found:
    """CESMD/CSMIP (and old CDMG) Volume 2: per channel a header, then accel, veloc and displ
    blocks; a file may hold several channels."""
    starts = [i for i, (_, text) in enumerate(lines) if _CESMD_ACCEL.match(text)]
    if not starts:
        raise InputError("no 'points of accel data equally spaced at' line in this Volume 2 "
                         "file", source=source)
    k, name = _chosen(len(starts), channel, "Volume 2", source)
    lineno, text = lines[starts[k]]
    match = _CESMD_ACCEL.match(text)
    npts = int(match["npts"])
    data = lines[starts[k] + 1:]
    if match["units"]:  # the current layout states its Fortran format, e.g. (8f10.5)
        found = values(data, source, width=field_width(text, lineno, source), count=npts)
    else:               # the old CDMG one states none; its fields are separated by blanks
        found = values(data, source, signs_split=True, count=npts)
    check_count(found, npts, lineno, source)
    units = canonical_units(match["units"] or match["old"], source, field=f"line {lineno}: units")
    label = _cesmd_label(lines, k)
    return Found(found, float(match["dt"]), units, channel=" ".join(filter(None, (name, label))),
                 layout="CESMD/CDMG Volume 2")


def _cesmd_label(lines: Lines, index: int) -> str:
    """'(Chan  1: 180 Deg)' from the first line of the index-th channel's header, if it says."""
    firsts = [text for _, text in lines if re.match(r"^Corrected accelerogram\b", text, re.I)]
    found = _CESMD_CHANNEL.search(firsts[index]) if index < len(firsts) else None
    return f"({' '.join(found.group().split())})" if found else ""


def read_cosmos(lines: Lines, source: str, channel: int | None) -> Found:
    """COSMOS (V2c): per channel text lines, integer and real headers, comment lines, a count
    line, values; a file may hold several channels, each from its own first line.

    The time step is real header #62, in ms (real #34 holds an unrelated 0.02).
    """
    starts = [i for i, (_, text) in enumerate(lines) if _COSMOS_FIRST.search(text)]
    k, name = _chosen(len(starts), channel, "COSMOS", source)
    lines = lines[starts[k]:starts[k + 1] if k + 1 < len(starts) else len(lines)]
    reals_at = line_index(lines, "Real-header values follow", source)
    comments_at = line_index(lines, "Comment line(s) follow", source)
    reals_lineno, reals_line = lines[reals_at]
    reals = values(lines[reals_at + 1:comments_at], source,
                   width=field_width(reals_line, reals_lineno, source))
    count_at = comments_at + 1 + int(lines[comments_at][1].split()[0])
    count_lineno, count_line = lines[count_at]
    match = _COSMOS_COUNT.match(count_line)
    if match is None or match["kind"].lower() != "acceleration":
        raise InputError(f"line {count_lineno}: {count_line!r}: not an acceleration record",
                         source=source)
    npts = int(match["npts"])
    found = values(lines[count_at + 1:], source, count=npts,
                   width=field_width(count_line, count_lineno, source))
    check_count(found, npts, count_lineno, source)
    units = canonical_units(match["units"], source, field=f"line {count_lineno}: units")
    return Found(found, float(reals[61]) / 1000.0, units, channel=name, layout="COSMOS")


def read_smc(lines: Lines, source: str, channel: int | None) -> Found:
    """USGS SMC: 11 text lines, 48 integers (8I10), 50 reals (5E15.7), comment lines, then
    cm/s^2 values (8E10.4) whose fields may fill their width.

    Integer #16 counts the comment lines, integer #17 the points; real #2 is samples/s.
    """
    one_channel(channel, "USGS SMC", source)
    integers = values(lines[11:17], source, width=_SMC_INTEGERS)
    reals = values(lines[17:27], source, width=_SMC_REALS)
    rate = float(reals[1])
    if rate >= _SMC_MISSING:
        raise InputError("this SMC file states no sampling rate (real header #2 is missing): "
                         "it is an uncorrected record of (time, value) pairs at uneven steps, "
                         "which cannot be run at one time step; use the corrected record of "
                         "the same station", source=source)
    npts = int(integers[16])
    found = values(lines[27 + int(integers[15]):], source, width=_SMC_VALUES, count=npts)
    check_count(found, npts, lines[13][0], source)  # integer #17 is on the third integer line
    return Found(found, 1.0 / rate, "cm/s^2", layout="USGS SMC")


def read_knet(lines: Lines, source: str, channel: int | None) -> Found:
    """NIED K-NET/KiK-net ASCII: 17 header lines, then integer counts.

    gal = counts x scale factor, less the mean (the counts carry the recorder's offset).
    """
    one_channel(channel, "K-NET/KiK-net", source)
    header = [text for _, text in lines[:17]]
    rate = float(_header_field(header, _KNET_RATE, "Sampling Freq(Hz)", source)["hz"])
    scale = _header_field(header, _KNET_SCALE, "Scale Factor", source)
    gal = values(lines[17:], source) * (float(scale["gal"]) / float(scale["counts"]))
    return Found(gal - gal.mean() if gal.size else gal, 1.0 / rate, "cm/s^2",
                 layout="K-NET/KiK-net")


def read_geonet(lines: Lines, source: str, channel: int | None) -> Found:
    """GeoNet V1A (uncorrected) and V2A (corrected): one to three channels, each 16 text lines,
    10 header lines, then its blocks of values in mm/s^2.

    The points are header row 4, value 1 (V1A) or 4 (V2A); the time step row 7, value 6; a
    V2A channel has velocity and displacement blocks after its acceleration (row 4, values 5-6).
    """
    corrected = not lines[0][1].lower().startswith("uncorrected")
    starts, i = [], 0
    while i < len(lines) and lines[i][1]:
        header = values(lines[i + _GEONET_TEXT:i + _GEONET_TEXT + _GEONET_HEADER], source)
        counts = header[30:40] if header.size == 100 else None
        if counts is None:
            raise InputError(f"line {lines[i + _GEONET_TEXT][0]}: a GeoNet header holds 100 "
                             f"numbers on 10 lines, this one {header.size}", source=source)
        starts.append((i, int(counts[3] if corrected else counts[0]), float(header[65])))
        blocks = counts[3:6] if corrected else counts[:1]
        i += _GEONET_TEXT + _GEONET_HEADER + sum(-(-int(n) // _GEONET_PER_LINE) for n in blocks)
    k, name = _chosen(len(starts), channel, "GeoNet", source)
    first, npts, dt = starts[k]
    found = values(lines[first + _GEONET_TEXT + _GEONET_HEADER:], source, width=_GEONET_WIDTH,
                   count=npts)
    check_count(found, npts, lines[first + _GEONET_TEXT + 3][0], source)
    component = lines[first + 12][1]  # "Component S90E"
    return Found(found / 10.0, dt, "cm/s^2",  # mm/s^2 -> cm/s^2
                 channel=" ".join(filter(None, (name, f"({component})"))),
                 layout=f"GeoNet {'V2A' if corrected else 'V1A'}")


def _header_field(header: list[str], pattern: re.Pattern, field: str, source: str) -> re.Match:
    for text in header:
        if match := pattern.match(text):
            return match
    raise InputError(f"no readable {field!r} line in the header", source=source)


# First-line signatures of the fixed layouts, checked before PEER and columns.
SIGNATURES = (
    (_COSMOS_FIRST, "COSMOS", read_cosmos),
    (re.compile(r"accelerogram\b.*\bGNS Science\b", re.I), "GeoNet", read_geonet),
    (re.compile(r"^Corrected accelerogram\b", re.I), "Volume 2", read_cesmd),
    (re.compile(r"^\d\s+(?:UN)?CORRECTED ACCELEROGRAM\b", re.I), "USGS SMC", read_smc),
    (re.compile(r"^Origin Time\b"), "K-NET/KiK-net", read_knet),
)
