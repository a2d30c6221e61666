"""Process life for the commands a parent starts (local workers, the demo's stack)."""

from __future__ import annotations

import argparse
import ctypes
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence

log = logging.getLogger(__name__)


def stop_event(exit_with_parent: bool = False) -> threading.Event:
    """An event set by SIGINT or SIGTERM (and, with ``exit_with_parent``, by the parent
    process going away): what a command's main loop waits on to shut down cleanly."""
    stop = threading.Event()
    _set_on_signals(stop, (signal.SIGINT, signal.SIGTERM))
    if exit_with_parent:
        die_with_parent()
        watch_parent(stop)
    return stop


def _set_on_signals(stop: threading.Event, signals: tuple[signal.Signals, ...]) -> None:
    """Set ``stop`` on any of ``signals``, from a thread: a handler that set it itself
    would take the event's lock, and a signal arriving while the main thread holds it
    (inside another ``set`` or a ``wait``, or a second SIGTERM during the first's handler)
    would deadlock the process for good. The handlers do nothing in Python; the
    interpreter's C handler writes each signal's number to a pipe a thread reads."""
    read, write = os.pipe()
    os.set_blocking(write, False)
    signal.set_wakeup_fd(write, warn_on_full_buffer=False)
    wanted = {int(s) for s in signals}
    for sig in signals:
        signal.signal(sig, lambda *_: None)

    def relay() -> None:
        while not wanted.intersection(os.read(read, 64)):
            pass
        stop.set()

    threading.Thread(target=relay, name="signals", daemon=True).start()


#: The environment variable a parent names itself in (:func:`child_env`): a child that
#: starts after its parent died would otherwise take its adopter for its parent.
PARENT_ENV = "DUALSIM_PARENT_PID"


def child_env() -> dict[str, str]:
    """The environment for a child this process starts and watches over."""
    return {**os.environ, PARENT_ENV: str(os.getpid())}


#: How long a process whose parent is gone may take to shut down cleanly before it
#: ends at once (a shutdown that hangs must not leave it running for good).
ORPHAN_EXIT_S = 3.0
PR_SET_PDEATHSIG = 1


#: prctl(2), looked up once here: a child between fork and exec (a ``preexec_fn``) must
#: not load a library, since another thread of the parent may have held the loader's
#: lock at the fork (a test process hung for good in Popen so).
_PRCTL = ctypes.CDLL(None, use_errno=True).prctl if sys.platform.startswith("linux") else None


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """Have the kernel send ``sig`` to this process when its parent ends, however it
    ends (Linux; for a child, called before exec). Elsewhere it does nothing."""
    if _PRCTL is not None:
        _PRCTL(PR_SET_PDEATHSIG, sig)


#: A fresh interpreter's first act: the parent-death signal, then exit if the parent that
#: started it is gone already, then the priority, then exec the command (the signal and
#: the priority outlive exec).
_GUARD = (
    f"import ctypes,os,sys;ctypes.CDLL(None).prctl({PR_SET_PDEATHSIG},int(sys.argv[1]));"
    "os.getppid()==int(sys.argv[2]) or os._exit(1);os.nice(int(sys.argv[3]));"
    "os.execvp(sys.argv[4],sys.argv[4:])"
)


def guarded(cmd: Sequence[str], sig: int = signal.SIGTERM, nice: int = 0) -> list[str]:
    """``cmd`` made to die with this process (Linux; elsewhere ``cmd`` as it is) and run
    ``nice`` steps lower, with no code run between fork and exec: a ``preexec_fn`` runs
    Python in the child of a threaded parent, and a lock another thread held at the fork
    hung such a child before exec for good (twice in test runs). A command guarded
    already is returned as it is."""
    if _PRCTL is None:
        return list(cmd)
    if list(cmd[2:4]) == ["-c", _GUARD]:
        return list(cmd)
    return [sys.executable, "-S", "-c", _GUARD, str(int(sig)), str(os.getpid()), str(nice), *cmd]


def watch_parent(stop: threading.Event, every_s: float = 0.5) -> None:
    """Set ``stop`` once the process that started this one is gone (this one is then
    adopted by another), however it ended: a parent killed outright sends no signal.
    A process that has not ended ``ORPHAN_EXIT_S`` after that ends at once."""
    named = os.environ.get(PARENT_ENV, "")
    parent = int(named) if named.isdigit() else os.getppid()

    def gone() -> bool:
        if os.getppid() == parent:
            return False
        log.warning("parent process %d is gone; stopping", parent)
        stop.set()
        deadline = threading.Timer(ORPHAN_EXIT_S, _exit_orphaned)
        deadline.daemon = True
        deadline.start()
        return True

    def watch() -> None:
        """Watch on after ``stop`` is set too: a shutdown that hangs once the parent is
        gone must still meet the deadline."""
        while not gone():
            time.sleep(every_s)

    if not gone():
        threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def _exit_orphaned() -> None:
    log.error("still running %g s after the parent went away; exiting now", ORPHAN_EXIT_S)
    logging.shutdown()
    os._exit(1)


def add_exit_with_parent(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--exit-with-parent",
        action="store_true",
        help="stop when the process that started this one ends (for stacks a parent runs)",
    )
