"""Process life for the commands a parent starts (local workers, the demo's stack)."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import threading

log = logging.getLogger(__name__)


def stop_event(exit_with_parent: bool = False) -> threading.Event:
    """An event set by SIGINT or SIGTERM (and, with ``exit_with_parent``, by the parent
    process going away): what a command's main loop waits on to shut down cleanly."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    if exit_with_parent:
        watch_parent(stop)
    return stop


#: The environment variable a parent names itself in (:func:`child_env`): a child that
#: starts after its parent died would otherwise take its adopter for its parent.
PARENT_ENV = "DUALSIM_PARENT_PID"


def child_env() -> dict[str, str]:
    """The environment for a child this process starts and watches over."""
    return {**os.environ, PARENT_ENV: str(os.getpid())}


def watch_parent(stop: threading.Event, every_s: float = 0.5) -> None:
    """Set ``stop`` once the process that started this one is gone (this one is then
    adopted by another), however it ended: a parent killed outright sends no signal."""
    named = os.environ.get(PARENT_ENV, "")
    parent = int(named) if named.isdigit() else os.getppid()

    def gone() -> bool:
        if os.getppid() == parent:
            return False
        log.warning("parent process %d is gone; stopping", parent)
        stop.set()
        return True

    def watch() -> None:
        while not stop.wait(every_s) and not gone():
            pass

    if not gone():
        threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def add_exit_with_parent(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--exit-with-parent",
        action="store_true",
        help="stop when the process that started this one ends (for stacks a parent runs)",
    )
