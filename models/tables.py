"""Reading TOML tables (run files, reality files) with one clear error per wrong key:
its dotted name, and what it should have been."""

from __future__ import annotations

from typing import Any

from models.errors import InputError

_KIND_NAMES = {"int": "an integer", "float": "a number", "str": "a string"}


def table(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InputError(f"{where}: must be a table")
    return value


def typed(value: Any, where: str, types: dict[str, str]) -> dict[str, Any]:
    """The table's keys checked against ``types`` (name -> "int", "float" or "str"):
    an unknown key or a wrong type is refused by its dotted name (``where`` "": the top
    level)."""
    out = {}
    for key, v in table(value, where or "the file").items():
        name = f"{where}.{key}" if where else key
        if key not in types:
            raise InputError(f"{name}: unknown key (known: {', '.join(sorted(types))})")
        kind = types[key]
        ok = {
            "int": isinstance(v, int) and not isinstance(v, bool),
            "float": isinstance(v, int | float) and not isinstance(v, bool),
            "str": isinstance(v, str),
        }[kind]
        if not ok:
            raise InputError(f"{name}: must be {_KIND_NAMES[kind]}, got {v!r}")
        out[key] = float(v) if kind == "float" else v
    return out
