"""The latching e-stop (ISO 13850, IEC 60204-1): once pressed, it stays pressed until a
console resets it, and the reset starts nothing.

The bridge sets it under the same lock its admission of executions and posture commands
reads it under, so nothing admitted after the press can start. It is kept on disk
(``<robot>.estop`` in the state folder): a bridge restarted after an e-stop comes up
latched.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path

from models.files import write_atomic

log = logging.getLogger("bridge")


class EstopLatch:
    def __init__(self, path: Path | None) -> None:
        self.path = path
        self._reason = ""
        self._file = threading.Lock()
        if path is not None and path.exists():
            self._reason = path.read_text().strip() or "an e-stop before the bridge restarted"
            log.warning("the e-stop is latched (%s): reset it from a console", self._reason)

    @property
    def reason(self) -> str:
        """Why the latched e-stop was pressed ("": not latched)."""
        return self._reason

    def press(self, reason: str) -> bool:
        """Latch (the bridge's lock held); True if it was not latched before. The first
        press's reason is kept."""
        if self._reason:
            return False
        self._reason = reason or "e-stop"
        return True

    def save(self) -> None:
        """Write the latch to disk (after the stop is on its way: it must not wait)."""
        with self._file:
            if self.path is not None and self._reason:
                write_atomic(self.path, self._reason + "\n")

    def reset(self) -> str:
        """Release the latch (the bridge's lock held); returns the reason it had."""
        with self._file:
            was, self._reason = self._reason, ""
            if self.path is not None:
                self.path.unlink(missing_ok=True)
        return was
