"""The robot's health as the bridge judges it before an execution: no joint hotter than
a limit, and not too many falls in the last hour.

A NAO's motors heat under load and NAOqi then cuts their stiffness (its temperature
status "hot"), which makes a kick fall; a robot that keeps falling is damaged or on the
wrong floor. The bridge counts every fall it sees (executions or not) in a file, one
line per fall, appended and flushed to disk, so neither a restart nor kill -9 forgets
them. Posture commands stay allowed: a fallen robot must still be stood up.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.robot.joints import JOINT_NAMES

log = logging.getLogger("bridge")
HOUR_S = 3600.0


@dataclass(frozen=True)
class HealthLimits:
    #: The hottest a joint's motor may be for an execution to start (deg C). Estimated:
    #: below the +85 deg C winding limit of the NAO's Maxon motors, with margin for the
    #: heat a kick adds.
    max_temperature_c: float = 70.0
    #: Falls in the last hour after which executions are refused.
    max_falls_per_hour: int = 3


class FallLog:
    """The times (unix s) of the falls this bridge saw, kept on disk."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self._times: list[float] = []
        if path is not None and path.exists():
            for n, line in enumerate(path.read_text().splitlines(), start=1):
                try:
                    self._times.append(float(line))
                except ValueError:  # a line cut short by a kill: the others still count
                    log.warning("%s:%d: unreadable fall record %r skipped", path, n, line)

    def add(self, when: float | None = None) -> None:
        when = time.time() if when is None else when
        self._times.append(when)
        if self.path is not None:
            with open(self.path, "a") as f:
                f.write(f"{when:.3f}\n")
                f.flush()
                os.fsync(f.fileno())

    def since(self, start: float) -> int:
        return sum(t >= start for t in self._times)

    def last_hour(self, now: float | None = None) -> int:
        return self.since((time.time() if now is None else now) - HOUR_S)


def hottest(temperature: np.ndarray) -> tuple[str, float]:
    """The hottest joint and its temperature."""
    i = int(np.argmax(temperature))
    return JOINT_NAMES[i], float(temperature[i])


def refusal(limits: HealthLimits, temperature: np.ndarray, falls_last_hour: int) -> str:
    """Why an execution must not start ("" if it may)."""
    joint, hot = hottest(temperature)
    if hot > limits.max_temperature_c:
        return (
            f"{joint} is at {hot:.0f} deg C, above the limit of {limits.max_temperature_c:g}: "
            "let the robot cool down (rest it, stiffness off)"
        )
    if falls_last_hour >= limits.max_falls_per_hour:
        times = "time" if falls_last_hour == 1 else "times"
        return (
            f"the robot fell {falls_last_hour} {times} in the last hour (limit "
            f"{limits.max_falls_per_hour}): check it and its floor before asking for more"
        )
    return ""
