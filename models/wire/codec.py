"""MessagePack payloads with a schema version, and field checks that name what is wrong.

Every payload is a map with ``"v"`` (schema version) and ``"kind"``. Decoding
never raises anything but :class:`MessageError`, so a role can turn any bad
input into one error reply or log line and keep serving.
"""

from __future__ import annotations

import builtins
import math
from typing import Any

import msgpack

from models.errors import InputError

SCHEMA_VERSION = 1
MAX_PAYLOAD = 16 * 1024 * 1024
#: Characters of a sent value an error message quotes.
QUOTE_LEN = 60


class MessageError(InputError):
    """A payload that cannot be decoded into the expected message."""


def brief(value: Any) -> str:
    """``repr(value)``, cut short: an error quotes what was sent, not all of it (a huge
    value would make a huge error, too long for its own reply)."""
    text = repr(value)
    return text if len(text) <= QUOTE_LEN else f"{text[: QUOTE_LEN - 3]}..."


def _binary_key_field(data: dict[Any, Any]) -> str | None:
    """The field of a message whose value holds a map with a key that is not text ("" for
    the message's own keys), or None. MessagePack allows binary keys; no message has them."""
    if not all(isinstance(key, str) for key in data):
        return ""
    for name, value in data.items():
        todo = [value]
        while todo:
            node = todo.pop()
            if isinstance(node, dict):
                if not all(isinstance(key, str) for key in node):
                    return name
                todo.extend(node.values())
            elif isinstance(node, list):
                todo.extend(node)
    return None


def pack(kind: str, body: dict[str, Any]) -> bytes:
    return msgpack.packb({"v": SCHEMA_VERSION, "kind": kind, **body}, use_bin_type=True)


def unpack(payload: bytes | None, kind: str) -> Fields:
    """Decode a payload that must be a ``kind`` message of this schema version."""
    if payload is None:
        raise MessageError(f"{kind}: empty payload")
    if len(payload) > MAX_PAYLOAD:
        raise MessageError(f"{kind}: payload of {len(payload)} bytes is over {MAX_PAYLOAD}")
    binary_keys = False

    def note_keys(node: dict[Any, Any]) -> dict[Any, Any]:
        nonlocal binary_keys
        binary_keys = binary_keys or not all(isinstance(key, str) for key in node)
        return node

    try:
        data = msgpack.unpackb(payload, raw=False, strict_map_key=True, object_hook=note_keys)
    except Exception as exc:  # msgpack raises many types for garbage
        raise MessageError(f"{kind}: not MessagePack ({type(exc).__name__})") from None
    if not isinstance(data, dict):
        raise MessageError(f"{kind}: payload must be a map, got {type(data).__name__}")
    if binary_keys:  # every check downstream may assume text keys (sorting them, say)
        field = _binary_key_field(data)
        where = f"field {field!r} must have" if field else "a message must have"
        raise MessageError(f"{kind}: {where} only text keys")
    if data.get("v") != SCHEMA_VERSION:
        raise MessageError(
            f"{kind}: schema version {brief(data.get('v'))}, expected {SCHEMA_VERSION}"
        )
    if data.get("kind") != kind:
        raise MessageError(f"expected a {kind!r} message, got {brief(data.get('kind'))}")
    return Fields(data, kind)


class Fields:
    """Typed access to a decoded map; each failure names the message and the field."""

    def __init__(self, data: dict[builtins.str, Any], where: builtins.str) -> None:
        self.data = data
        self.where = where

    def _get(self, name: builtins.str) -> Any:
        if name not in self.data:
            raise MessageError(f"{self.where}: missing field {name!r}")
        return self.data[name]

    def _bad(self, name: builtins.str, what: builtins.str) -> MessageError:
        return MessageError(f"{self.where}: field {name!r} {what}")

    def str(self, name: builtins.str, max_len: builtins.int = 10_000) -> builtins.str:
        value = self._get(name)
        if not isinstance(value, str) or len(value) > max_len:
            raise self._bad(name, f"must be a string of at most {max_len} characters")
        return value

    def int(
        self, name: builtins.str, lo: builtins.int | None = None, hi: builtins.int | None = None
    ) -> builtins.int:
        value = self._get(name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self._bad(name, "must be an integer")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self._bad(name, f"= {value} is outside [{lo}, {hi}]")
        return value

    def float(
        self, name: builtins.str, lo: builtins.float | None = None, hi: builtins.float | None = None
    ) -> builtins.float:
        value = self._get(name)
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise self._bad(name, "must be a finite number")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self._bad(name, f"= {value} is outside [{lo}, {hi}]")
        return float(value)

    def float_or_none(
        self, name: builtins.str, lo: builtins.float | None = None, hi: builtins.float | None = None
    ) -> builtins.float | None:
        """A field that may say "not measured": None when absent or null, else as
        :meth:`float`."""
        return None if self.data.get(name) is None else self.float(name, lo, hi)

    def bool(self, name: builtins.str) -> builtins.bool:
        value = self._get(name)
        if not isinstance(value, bool):
            raise self._bad(name, "must be true or false")
        return value

    def map(self, name: builtins.str) -> Fields:
        value = self._get(name)
        if not isinstance(value, dict):
            raise self._bad(name, "must be a map")
        return Fields(value, f"{self.where}.{name}")

    def list(self, name: builtins.str, max_len: builtins.int = 100_000) -> builtins.list[Any]:
        value = self._get(name)
        if not isinstance(value, list) or len(value) > max_len:
            raise self._bad(name, f"must be a list of at most {max_len} items")
        return value

    def maps(self, name: builtins.str, max_len: builtins.int = 100_000) -> builtins.list[Fields]:
        items = self.list(name, max_len)
        if not all(isinstance(item, dict) for item in items):
            raise self._bad(name, "must be a list of maps")
        return [Fields(item, f"{self.where}.{name}[{i}]") for i, item in enumerate(items)]

    def optional(self, name: builtins.str) -> builtins.bool:
        return name in self.data
