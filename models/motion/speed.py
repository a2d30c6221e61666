"""What playing a motion at a speed means, everywhere (docs/design.md, "The motion and
the fitness").

A motion of ``motion_s`` seconds of motion time (the paper's T) played at speed ``s``
runs **all** of it over ``motion_s / s`` seconds of wall time, then holds its last pose
for ``settle_s`` (a robot must still be standing once the motion has ended). The
evaluator, the gate, the study, the mock robot, the bridge and the renderer take their
timing from :class:`Playback`, so 0.25 means the same to all of them.

The fitness's t (the paper's time upright, up to T) is the share of the whole playback
the robot stood, in seconds of T: a robot that stands through a slowed motion and its
settle has stood for all ``motion_s`` of it (and scores the paper's 500 for standing
still); one that falls during the settle loses the share it did not stand. At full speed
without a settle this is the paper's time upright, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

from models.checks import number

#: How long a robot is watched after a slowed motion (s): long enough for a lean to fall.
SETTLE_S = 1.0


@dataclass(frozen=True)
class Playback:
    motion_s: float
    speed: float = 1.0
    settle_s: float = 0.0

    def __post_init__(self) -> None:
        number("playback motion_s", self.motion_s, 0.0, 3600.0)
        number("playback speed", self.speed, 1e-3, 1.0)
        number("playback settle_s", self.settle_s, 0.0, 600.0)

    @property
    def motion_wall_s(self) -> float:
        """Wall time the motion itself takes."""
        return self.motion_s / self.speed

    @property
    def wall_s(self) -> float:
        """Wall time of the whole playback: the motion, then the settle."""
        return self.motion_wall_s + self.settle_s

    def credited_time(self, upright_wall_s: float) -> float:
        """The fitness's t after standing ``upright_wall_s`` of wall time."""
        if self.wall_s <= 0:
            return 0.0
        return self.motion_s * min(max(upright_wall_s, 0.0) / self.wall_s, 1.0)
