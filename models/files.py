"""Reading user files with one clear error for every way they can be wrong."""

from __future__ import annotations

import json
import math
import os
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from models.errors import InputError

T = TypeVar("T")


def read_text(path: str | Path) -> str:
    path = Path(path)
    try:
        return path.read_text("utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text") from None


def read_json(path: str | Path) -> Any:
    try:
        return json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not JSON ({exc.msg} at line {exc.lineno})") from None


def load_toml(path: str | Path, build: Callable[[dict[str, Any]], T]) -> T:
    """``build`` of the TOML file's table; every error names the file."""
    try:
        data = tomllib.loads(read_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not TOML ({exc})") from None
    try:
        return build(data)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def write_atomic(path: Path, text: str) -> None:
    """Replace ``path`` with ``text`` so that a crash leaves the old or the new file,
    never half of one, and the new one is on the disk when this returns: the file and
    then its folder's entry are fsynced (a used ticket nonce must survive a power cut
    before the robot moves on it)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)
    finally:
        os.close(folder)


def is_number(value: Any) -> bool:
    """A finite int or float that fits a float (JSON integers can be of any size)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False
