"""Saying a repeated complaint once in a while, not at the rate it happens."""

from __future__ import annotations

import time
from collections.abc import Callable

#: The same complaint is said at most this often.
EVERY_S = 5.0


class Throttle:
    """``throttle(topic, text)`` passes ``text`` to ``say`` unless the same topic was said
    in the last ``every_s`` seconds (a 100 Hz failure must not flood a log)."""

    def __init__(self, say: Callable[[str], object], every_s: float = EVERY_S) -> None:
        self._say, self._every = say, every_s
        self._last: dict[str, float] = {}

    def __call__(self, topic: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last.get(topic, -self._every) >= self._every:
            self._last[topic] = now
            self._say(text)
