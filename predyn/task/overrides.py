"""``--set TABLE.KEY=VALUE`` on the command line: one value of a task file changed for one
run, without editing the file — the "what if?" a user tries next.

VALUE is read as a TOML value (``0.2``, ``true``, ``"snopt"``, ``{ mu_init = 1e-3 }``);
anything that is not one is taken as a string (``solver.name=snopt``). The changed
task is then checked like a file: a wrong key or value is refused naming it.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Sequence
from typing import Any

from predyn.errors import InputError


def parse_value(text: str) -> Any:
    """A TOML value, or ``text`` itself when it is not one."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def with_overrides(data: dict[str, Any], overrides: Sequence[str], source: str) -> dict[str, Any]:
    """A copy of a task file's tables with each ``dotted.key=value`` of ``overrides`` set
    (tables created where the file has none); ``source`` names the file in errors."""
    out = copy.deepcopy(data)
    for item in overrides:
        key, sep, text = item.partition("=")
        path = key.strip().split(".")
        if not sep or not all(path):
            raise InputError(source, f"--set {item}", "expected TABLE.KEY=VALUE, e.g. stairs.step_height=0.2")
        table = out
        for depth, part in enumerate(path[:-1]):
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise InputError(source, f"--set {item}", f"{'.'.join(path[:depth + 1])} is a value, not a table")
        table[path[-1]] = parse_value(text.strip())
    return out
