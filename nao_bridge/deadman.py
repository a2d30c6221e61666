"""The operator's dead-man: heartbeats in, and whether one came recently enough."""

from __future__ import annotations

import logging
import time

log = logging.getLogger("bridge")


class DeadMan:
    """The latest operator heartbeat; executions need one younger than ``timeout_s``."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = timeout_s
        self._at: float | None = None
        #: Who holds it now, for the log; None while nobody does.
        self._operator: str | None = None

    def beat(self, operator: str) -> None:
        self._at = time.monotonic()
        if self._operator is None:
            self._operator = operator or "an operator"
            log.info("%s holds the dead-man", self._operator)

    def age(self) -> float | None:
        """Seconds since the last heartbeat; None before the first."""
        at = self._at
        return None if at is None else time.monotonic() - at

    def held(self) -> bool:
        age = self.age()
        return age is not None and age <= self.timeout_s

    def lost(self) -> str:
        """Why it is not held ("" if it is)."""
        age = self.age()
        if age is not None and age <= self.timeout_s:
            return ""
        lost = "none received" if age is None else f"none for {age:.2f} s"
        return f"operator heartbeat lost ({lost}, timeout {self.timeout_s:g} s)"

    def check(self) -> None:
        """Log an operator letting go (or vanishing), once."""
        age, operator = self.age(), self._operator
        if operator is not None and age is not None and age > self.timeout_s:
            self._operator = None
            log.info("%s let go of the dead-man (no heartbeat for %.1f s)", operator, age)
