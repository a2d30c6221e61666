"""One content id for every value whose identity is its content: settings, run configs,
scenarios, motions. Canonical JSON (sorted keys, no spaces) hashed with SHA-256, so the
same value has the same id on every machine and in every process."""

from __future__ import annotations

import hashlib
import json
from typing import Any


def content_id(value: Any, length: int = 16) -> str:
    """The first ``length`` hex digits of SHA-256 over ``value`` as canonical JSON."""
    blob = json.dumps(value, sort_keys=True, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()[:length]
