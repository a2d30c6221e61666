"""HMAC tags under the ticket key for the evolver's answers to a bridge (a ticket still
stands, an outcome is stored): only a holder of the key can give them. Each kind of
answer has a prefix of its own, so no tag can pass for another kind's or a ticket's."""

from __future__ import annotations

import hashlib
import hmac
import json


def tag(key: bytes, prefix: str, *parts: str | bool) -> str:
    """The hex HMAC-SHA256 over the JSON array ``[prefix, *parts]``."""
    return hmac.new(key, json.dumps([prefix, *parts]).encode(), hashlib.sha256).hexdigest()


def matches(key: bytes, signature: str, prefix: str, *parts: str | bool) -> bool:
    """Whether ``signature`` is :func:`tag` of these parts (a constant-time compare)."""
    return hmac.compare_digest(tag(key, prefix, *parts), signature)
