"""Work queues and queryables served from one thread of their own.

A Zenoh queryable callback that blocks holds up every later query (docs/design.md, "Roles
and keys"), so queries that take work are queued by the callback and answered, one at a time, from
a thread: the handler turns a payload into ``(ok, reply)``, ``ok`` replies on the key
given (or the query's own), anything else is an error reply; every query is dropped
once answered, whatever happened.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import TypeVar

import zenoh

#: A query's payload (None when it has none) -> (ok, reply payload or error payload).
Handler = Callable[[bytes | None], tuple[bool, bytes]]
T = TypeVar("T")
#: How often a waiting consumer looks at its stop event (s).
POLL_S = 0.2

log = logging.getLogger(__name__)


def consume(items: queue.Queue[T], stop: threading.Event, handle: Callable[[T], None]) -> None:
    """Hand each item to ``handle``, in order, until ``stop`` is set: the loop of every
    thread that works off a queue. What ``handle`` raises ends the loop."""
    while not stop.is_set():
        try:
            item = items.get(timeout=POLL_S)
        except queue.Empty:
            continue
        handle(item)


def answer(query: zenoh.Query, handle: Handler, key: str | None = None) -> None:
    """Answer one query with ``handle``'s verdict and drop it."""
    try:
        payload = query.payload.to_bytes() if query.payload is not None else None
        ok, reply = handle(payload)
        if ok:
            query.reply(key if key is not None else query.key_expr, reply)
        else:
            query.reply_err(reply)
    except zenoh.ZError as exc:
        log.warning("a reply on %s failed: %s", query.key_expr, exc)
    finally:
        query.drop()


class Inbox:
    """Queryables whose queries wait in one queue and are answered in arrival order."""

    def __init__(self, session: zenoh.Session, name: str) -> None:
        self.session, self.name = session, name
        self._queue: queue.Queue[tuple[zenoh.Query, Handler, str | None]] = queue.Queue()
        self._queryables: list[zenoh.Queryable] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def add(self, key: str, handle: Handler, reply_on: str | None = None) -> None:
        """Serve queries on ``key`` with ``handle``; replies go on ``reply_on`` (default:
        the query's key expression)."""
        self._queryables.append(
            self.session.declare_queryable(key, lambda q: self._queue.put((q, handle, reply_on)))
        )

    def start(self) -> None:
        """Serve from a thread of the inbox's own until :meth:`close`."""
        self._thread = threading.Thread(
            target=self.run, args=(self._stop,), name=self.name, daemon=True
        )
        self._thread.start()

    def run(self, stop: threading.Event) -> None:
        """Serve on the calling thread until ``stop`` is set."""
        consume(self._queue, stop, lambda item: answer(*item))

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)
        for q in self._queryables:
            q.undeclare()
        self._queryables.clear()
