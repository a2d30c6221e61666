"""One thread that stops the robot, so a stop never waits behind anything else.

E-stops, the dead-man and falls ask for a halt from wherever they are noticed (a Zenoh
callback, the state loop, the player); the stopper runs each at once. It counts the
halts under way, so the bridge starts nothing new until they are done.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable

from nao_bridge.player import Player
from runtime.inbox import consume

log = logging.getLogger("bridge")


class Stopper:
    def __init__(self, player: Player) -> None:
        self.player = player
        self._requests: queue.Queue[tuple[bool, Callable[[], None] | None]] = queue.Queue()
        self._cond = threading.Condition()
        self._pending = 0
        self._closed = threading.Event()
        self._thread = threading.Thread(target=self._run, name="stopper", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._closed.set()
        self._thread.join(5)

    def request(self, relax: bool, then: Callable[[], None] | None = None) -> None:
        """Halt the robot (and relax it if asked), then call ``then``."""
        with self._cond:
            self._pending += 1
        self._requests.put((relax, then))

    @property
    def pending(self) -> int:
        with self._cond:
            return self._pending

    def wait_idle(self, timeout: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self._pending == 0, timeout)

    def _run(self) -> None:
        consume(self._requests, self._closed, self._halt)

    def _halt(self, request: tuple[bool, Callable[[], None] | None]) -> None:
        relax, then = request
        try:
            self.player.halt(relax)
        except Exception:  # the stopper thread must outlive any one stop
            log.exception("a stop failed")
        finally:
            with self._cond:
                self._pending -= 1
                self._cond.notify_all()
            if then is not None:
                then()
