"""The result of one simulated kick trial."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from models.checks import flag, integer, number, text
from models.errors import InputError
from models.task.path import Sample, checked


@dataclass(frozen=True)
class Episode:
    engine: str
    fitness: float
    #: Time upright (s): the fall time, or the episode length without a fall.
    upright_time: float
    fell: bool
    #: Why the episode ended early: "tilt", "contact:<link>", or "" without a fall.
    fall_cause: str
    #: Ball travel (m) until the fall or the end, forward (+x) and left (+y).
    ball_dx: float
    ball_dy: float
    #: Largest torso tilt from vertical while upright (deg).
    max_tilt: float
    steps: int
    wall_s: float
    #: The playback's speed, and the t of the fitness: T times the share of the playback
    #: (the motion, then its settle) the robot stood (:mod:`models.motion.speed`); at full
    #: speed without a settle, the time upright.
    speed: float = 1.0
    motion_time: float = -1.0
    #: Where the robot went, sparsely (:mod:`models.task.path`); empty in older stores.
    path: tuple[Sample, ...] = ()

    def __post_init__(self) -> None:
        if self.motion_time < 0:  # full speed, no settle: wall time is motion time
            object.__setattr__(self, "motion_time", self.upright_time)

    def to_dict(self) -> dict[str, Any]:
        """Plain lists for the path, as JSON and msgpack give them back."""
        return asdict(self) | {"path": [list(s) for s in self.path]}

    @classmethod
    def from_dict(cls, data: Any) -> Episode:
        """Checked field by field: episodes arrive from other processes and machines."""
        if not isinstance(data, dict):
            raise InputError("episode: must be a map")
        names = {f.name for f in fields(cls)}
        missing = sorted(names - set(data) - set(_ADDED))
        unknown = sorted(set(data) - names)
        if missing or unknown:
            raise InputError(
                f"episode: missing {missing or 'nothing'}, unknown {unknown or 'nothing'}"
            )
        big = 1e12
        return cls(
            engine=text("episode engine", data["engine"], 50),
            fitness=number("episode fitness", data["fitness"], 0.0, big),
            upright_time=number("episode upright_time", data["upright_time"], 0.0, big),
            fell=flag("episode fell", data["fell"]),
            fall_cause=text("episode fall_cause", data["fall_cause"], 200),
            ball_dx=number("episode ball_dx", data["ball_dx"], -big, big),
            ball_dy=number("episode ball_dy", data["ball_dy"], -big, big),
            max_tilt=number("episode max_tilt", data["max_tilt"], 0.0, 180.0),
            steps=integer("episode steps", data["steps"], 0, 10**12),
            wall_s=number("episode wall_s", data["wall_s"], 0.0, big),
            speed=number("episode speed", data.get("speed", 1.0), 1e-3, 1.0),
            motion_time=number(
                "episode motion_time", data.get("motion_time", data["upright_time"]), 0.0, big
            ),
            path=checked(data.get("path", ())),
        )


#: Fields added after the first stores were written: older episodes read as full speed.
_ADDED = ("speed", "motion_time", "path")
