"""The record layouts, told apart by content: fixed layouts by their first line (fixed), PEER
by its NPTS/DT line and ESM by its keys (headers), anything else as text columns (columns).

Each reader returns what it found (text.Found): the values in the file's units, and the time
step, units and channel it states, or None where it states none.
"""
from __future__ import annotations

from ...errors import InputError
from .columns import read_columns
from .fixed import SIGNATURES
from .headers import ESM_FIRST, PEER_NPTS_DT, read_esm, read_peer
from .text import UNIT_SPELLINGS, UNITS_HELP, Found, canonical_units, numbered_lines

__all__ = ["Found", "UNIT_SPELLINGS", "UNITS_HELP", "canonical_units", "numbered_lines",
           "read_any"]


def read_any(lines, source: str, channel: int | None) -> Found:
    """Pick the layout from the content and read it (channel: 1-based, None for the default)."""
    text_lines = [(lineno, text) for lineno, text in lines if text]
    first = text_lines[0][1] if text_lines else ""
    for signature, layout, reader in SIGNATURES:
        if signature.search(first):
            try:
                return reader(lines, source, channel)
            except IndexError:  # a fixed layout ran past the end of the file
                raise InputError(f"the file ends inside its {layout} header",
                                 source=source) from None
    if ESM_FIRST.match(first):
        return read_esm(text_lines, source, channel)
    for i, (_, text) in enumerate(text_lines[:4]):
        for pattern in PEER_NPTS_DT:
            if match := pattern.search(text):
                return read_peer(text_lines, i, match, source, channel)
    return read_columns(text_lines, source, channel)
