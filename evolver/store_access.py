"""Who may write a run store, and how every access is made: one evolver holds the file
(:func:`exclusive`, a lock the kernel drops however the process ends), and each read or
write is one SQLite transaction under the connection's thread lock (:class:`Transaction`),
which :class:`evolver.store.RunStore` hands out to its own methods and to the tables other
modules keep in the same file (the gate's, the predictor's)."""

from __future__ import annotations

import contextlib
import fcntl
import os
import sqlite3
import threading
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType

from models.errors import InputError


class StoreLocked(InputError):
    """Another evolver holds this run store."""


class StoreBusy(InputError):
    """Another connection held the store's write lock longer than the busy timeout."""


@contextlib.contextmanager
def exclusive(path: Path) -> Iterator[None]:
    """Hold ``<db>.lock`` for as long as this evolver runs: the store has one writer.
    The kernel drops the lock when the process ends, however it ends (kill -9 too)."""
    lock_path = path.with_name(path.name + ".lock")
    fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            raise StoreLocked(f"{path} is in use by another evolver (pid {holder})") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        yield
    finally:
        os.close(fd)


class Transaction:
    """The connection's thread lock and one SQLite transaction, entered as ``with``: it
    gives the connection, commits on a clean exit and rolls back on an exception. A
    transaction that cannot begin releases the lock again (else every later store call
    would wait for ever)."""

    def __init__(
        self, db: sqlite3.Connection, lock: threading.Lock, begin: str, path: Path
    ) -> None:
        self._db, self._lock, self._begin, self._path = db, lock, begin, path

    def __enter__(self) -> sqlite3.Connection:
        self._lock.acquire()
        try:
            self._db.execute(self._begin)
        except sqlite3.OperationalError as exc:
            self._lock.release()
            raise StoreBusy(f"{self._path}: {exc} (another process writes it)") from None
        except BaseException:
            self._lock.release()
            raise
        return self._db

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self._db.execute("COMMIT" if exc_type is None else "ROLLBACK")
        finally:
            self._lock.release()
