"""Checked reading of TOML tables: every key known, every value of the right kind.

Each problem raises :class:`predyn.errors.InputError` naming the file, the entry and
what is allowed, so the command line can print one clear line and exit with code 2.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Iterable

from predyn.errors import InputError


def load_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file or raise InputError naming the file and the syntax error."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise InputError(str(path), "", "file not found") from None
    except IsADirectoryError:
        raise InputError(str(path), "", "is a directory, expected a TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(str(path), "", f"not valid TOML: {exc}") from None


class Table:
    """A TOML table being read: tracks which keys were used so leftovers are reported."""

    def __init__(self, data: Any, source: str, where: str) -> None:
        if not isinstance(data, dict):
            raise InputError(source, where, f"expected a table, got {type(data).__name__}")
        self.data, self.source, self.where = data, source, where
        self._used: set[str] = set()

    def fail(self, problem: str, key: str | None = None) -> InputError:
        where = f"{self.where}.{key}" if key and self.where else (key or self.where)
        return InputError(self.source, where, problem)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ..., ) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is ...:
                raise self.fail("required key is missing", key)
            return default
        return self.data[key]

    def number(self, key: str, default: Any = ..., *, low: float | None = None, high: float | None = None,
               positive: bool = False, infinity: bool = False) -> float:
        """A number in [low, high]; ``infinity``: ``inf`` is allowed too (meaning no bound)."""
        value = self.raw(key, default)
        if infinity and value == math.inf:
            return math.inf
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(f"expected a finite number{' or inf' if infinity else ''}, got {value!r}", key)
        if positive and value <= 0:
            raise self.fail(f"must be positive, got {value!r}", key)
        self._in_range(key, value, low, high)
        return float(value)

    def integer(self, key: str, default: Any = ..., *, low: int | None = None, high: int | None = None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(f"expected an integer, got {value!r}", key)
        self._in_range(key, value, low, high)
        return value

    def _in_range(self, key: str, value: float, low: float | None, high: float | None) -> None:
        """Refuse ``value`` outside [low, high] (None: no bound on that side), naming the range."""
        if low is not None and high is not None and not low <= value <= high:
            raise self.fail(f"{value!r} is outside the allowed range [{low}, {high}]", key)
        if low is not None and value < low:
            raise self.fail(f"must be at least {low}, got {value!r}", key)
        if high is not None and value > high:
            raise self.fail(f"must be at most {high}, got {value!r}", key)

    def string(self, key: str, default: Any = ..., *, choices: Iterable[str] | None = None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.fail(f"expected a string, got {value!r}", key)
        if choices is not None and value not in set(choices):
            allowed = ", ".join(repr(c) for c in choices)
            raise self.fail(f"{value!r} is not one of the allowed values: {allowed}", key)
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.fail(f"expected true or false, got {value!r}", key)
        return value

    def vector(self, key: str, length: int, default: Any = ...) -> list[float]:
        value = self.raw(key, default)
        ok = isinstance(value, list) and len(value) == length and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
        if not ok:
            raise self.fail(f"expected a list of {length} finite numbers, got {value!r}", key)
        return [float(v) for v in value]

    def table(self, key: str, default: Any = ...) -> "Table":
        value = self.raw(key, {} if default is ... else default)
        if key not in self.data and default is ...:
            raise self.fail("required table is missing", key)
        where = f"{self.where}.{key}" if self.where else key
        return Table(value, self.source, where)

    def tables(self, key: str) -> list["Table"]:
        """An array of tables ``[[key]]``; each entry named ``key #i`` (1-based)."""
        value = self.raw(key, [])
        if not isinstance(value, list):
            raise self.fail("expected an array of tables", key)
        return [Table(v, self.source, f"[[{key}]] #{i + 1}") for i, v in enumerate(value)]

    def done(self) -> None:
        """Raise on keys that were present but never read."""
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            allowed = ", ".join(sorted(self._used))
            raise self.fail(f"unknown key {unknown[0]!r} (allowed here: {allowed})", unknown[0])
