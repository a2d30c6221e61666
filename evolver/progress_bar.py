"""Headless progress: a live bar with ETA on a terminal, one log line per generation
otherwise (so a log file stays readable)."""

from __future__ import annotations

import logging
import sys
import time
from typing import TextIO

from models.wire.telemetry import Progress

log = logging.getLogger("evolver")


def duration(seconds: float) -> str:
    seconds = round(seconds)
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s"


class ConsoleProgress:
    def __init__(self, stream: TextIO = sys.stderr, width: int = 24) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.width = width

    def __call__(self, p: Progress) -> None:
        done = p.generation + 1
        text = (
            f"gen {done}/{p.generations}  best {p.best:8.1f}  mean {p.mean:8.1f}  "
            f"{p.evals_per_s:5.1f} eval/s  {p.workers} workers  ETA {duration(p.eta_s)}"
        )
        if not self.tty:
            log.info("%s", text)
            return
        filled = round(self.width * done / p.generations)
        bar = "#" * filled + "." * (self.width - filled)
        end = "\n" if done == p.generations else ""
        self.stream.write(f"\r[{bar}] {text}\x1b[K{end}")
        self.stream.flush()


class StudyProgress:
    """Things done of a long offline job (a study's episodes): a live count on a
    terminal, a log line per tenth otherwise."""

    def __init__(
        self, label: str = "study", unit: str = "episodes", stream: TextIO = sys.stderr
    ) -> None:
        self.label, self.unit = label, unit
        self.stream = stream
        self.tty = stream.isatty()
        self._start = time.monotonic()
        self._logged = -1

    def __call__(self, done: int, total: int) -> None:
        spent = time.monotonic() - self._start
        eta = spent * (total - done) / done if done else 0.0
        text = f"{self.label}: {done}/{total} {self.unit}  ETA {duration(eta)}"
        if self.tty:
            self.stream.write(f"\r{text}\x1b[K")
        elif 10 * done // total > self._logged:
            self._logged = 10 * done // total
            log.info("%s", text)

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
