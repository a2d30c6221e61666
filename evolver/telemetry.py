"""What the evolver tells the system: progress per generation, status on request."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

import zenoh

from models.vocab import RunState
from models.wire.keys import RUN_PROGRESS, RUN_STATUS
from models.wire.telemetry import Progress, Status
from runtime.inbox import answer

log = logging.getLogger("evolver.telemetry")


class Telemetry:
    def __init__(
        self,
        session: zenoh.Session,
        run: str,
        config: dict[str, Any],
        settings: dict[str, Any],
        workers: Callable[[], list[dict[str, Any]]],
        history: list[Progress],
    ) -> None:
        self.run = run
        self._config, self._settings, self._workers = config, settings, workers
        self._history = list(history)
        self._state: str = RunState.RUNNING
        self._lock = threading.Lock()
        self._publisher = session.declare_publisher(
            RUN_PROGRESS.build(run=run), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._status_key = RUN_STATUS.build(run=run)
        # Replying from a snapshot is quick, so answering in Zenoh's callback is safe.
        self._queryable = session.declare_queryable(self._status_key, self._on_status)

    def _on_status(self, query: zenoh.Query) -> None:
        answer(query, lambda _: (True, self.status().encode()), self._status_key)

    def status(self) -> Status:
        with self._lock:
            history, state = tuple(self._history), self._state
        return Status(
            self.run, state, self._config, self._settings, history, tuple(self._workers())
        )

    def publish(self, progress: Progress) -> None:
        with self._lock:
            self._history.append(progress)
        self._publisher.put(progress.encode())

    def set_state(self, state: str) -> None:
        with self._lock:
            self._state = state

    def close(self) -> None:
        self._queryable.undeclare()
        self._publisher.undeclare()
