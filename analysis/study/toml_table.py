"""Reading a TOML table key by key, so that every bad key is named in its error.

Each get() takes the key off the table; done() then refuses whatever is left (an unknown key,
most often a typo), listing the keys the table knows.
"""
from __future__ import annotations

import math
from typing import Any, Callable

from ..errors import InputError

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

_MISSING = object()
_TYPE_NAMES = {float: "a number", int: "an integer", str: "a string", bool: "true or false",
               list: "a list", dict: "a table", object: "a value"}


class Table:
    """One TOML table, with where it came from ('demo.toml: [friction]') for the errors."""

    def __init__(self, data: Any, source: str, known: tuple[str, ...]):
        if not isinstance(data, dict):
            raise InputError(f"must be a table, got {data!r}", source=source)
        self.data, self.source, self.known = dict(data), source, known
        self._left = dict(data)

    def error(self, key: str, message: str) -> InputError:
        return InputError(f"{key} = {self.data.get(key)!r} {message}", source=self.source)

    def get(self, key: str, kind: type, default: Any = _MISSING,
            check: Callable[[Any], str | None] | None = None) -> Any:
        """The value of key, of the given kind; check(value) returns what is wrong, or None."""
        if key not in self._left:
            if key in self.data:
                raise AssertionError(f"{key} read twice")
            if default is _MISSING:
                raise InputError(f"missing key {key!r}", source=self.source)
            return default
        value = self._left.pop(key)
        value = _as_kind(value, kind)
        if value is None:
            raise self.error(key, f"must be {_TYPE_NAMES[kind]}")
        problem = check(value) if check else None
        if problem:
            raise self.error(key, problem)
        return value

    def numbers(self, key: str, check: Callable[[float], str | None] | None = None
                ) -> tuple[float, ...]:
        """A non-empty list of numbers (a bare number is a list of one)."""
        raw = self.get(key, object)
        items = raw if isinstance(raw, list) else [raw]
        if not items:
            raise self.error(key, "must list at least one number")
        numbers = []
        for i, item in enumerate(items):
            x = _as_kind(item, float)
            problem = "is not a number" if x is None else (check(x) if check else None)
            if problem:
                where = f"{key}[{i}]" if isinstance(raw, list) else key
                raise InputError(f"{where} = {item!r} {problem}", source=self.source)
            numbers.append(x)
        return tuple(numbers)

    def table(self, key: str, known: tuple[str, ...]) -> Table:
        """A sub-table, read the same way."""
        return Table(self.get(key, dict), self.child(key), known)

    def child(self, key: str) -> str:
        """What a sub-table of key is called in errors: 'demo.toml: [friction.mu_d]'."""
        return (f"{self.source.rstrip(']')}.{key}]" if self.source.endswith("]")
                else f"{self.source} [{key}]")

    def done(self) -> None:
        if self._left:
            key = sorted(self._left)[0]
            raise InputError(f"unknown key {key!r} (known: {', '.join(self.known)})",
                             source=self.source)


def _as_kind(value: Any, kind: type) -> Any:
    """value as kind, or None where TOML gave something else (true is not a number)."""
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None
        return float(value) if math.isfinite(value) else None
    if kind is int:
        return value if isinstance(value, int) and not isinstance(value, bool) else None
    return value if isinstance(value, kind) else None


def positive(x: float) -> str | None:
    return None if x > 0 else "must be positive"


def non_negative(x: float) -> str | None:
    return None if x >= 0 else "must not be negative"


def one_of(*choices: str) -> Callable[[str], str | None]:
    def check(value: str) -> str | None:
        return None if value in choices else f"must be one of {', '.join(choices)}"
    return check


def load_toml(text: str, path) -> dict:
    """The TOML text of the file at path as a dict; InputError naming the file and the line
    where it is not TOML."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", source=str(path)) from None
