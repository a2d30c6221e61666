"""What an execution on a robot measured, as the outcome carries it (and the evolver
stores it): how well the robot tracked the commanded motion and what it cost the robot
(:class:`Summary`), and the trajectory sampled at about 10 Hz (:class:`Trajectory`);
with the checked decoders of joint lists the robot's messages share.

``Summary``::

    {"duration_s", "samples", "rms_error", "max_error", "joint_rms": [24],
     "max_tilt_deg", "trajectory": Trajectory | None,
     "peak_temperature": [24], "peak_current": [24], "joint_load": [24],  # [] unmeasured
     "ball_m": m | None}  # None (or absent): not measured

``Trajectory``: ``{"t": [s], "commanded": [[24]], "measured": [[24]], "tilt": [deg]}``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from models.robot.joints import N_JOINTS
from models.wire.codec import Fields, MessageError

#: The farthest a ball may be said to have gone either way (m): past any pitch.
BALL_RANGE_M = 100.0
#: The most samples a trajectory (or any list of numbers in these messages) carries.
MAX_TRAJECTORY = 100_000


def joint_angles(f: Fields, name: str, allow_empty: bool = False) -> list[float]:
    """A list of 24 finite numbers (or, if allowed, an empty list)."""
    values = f.list(name, N_JOINTS)
    if allow_empty and not values:
        return []
    if len(values) != N_JOINTS:
        raise MessageError(f"{f.where}: field {name!r} must have {N_JOINTS} numbers")
    probe = Fields({str(i): v for i, v in enumerate(values)}, f"{f.where}.{name}")
    return [probe.float(str(i)) for i in range(N_JOINTS)]


def _rows(f: Fields, name: str, n: int) -> list[list[float]]:
    """``n`` rows of joint angles (a sampled trajectory's)."""
    rows = f.list(name, MAX_TRAJECTORY)
    if len(rows) != n:
        raise MessageError(f"{f.where}: field {name!r} must have {n} rows")
    holder = Fields({str(i): r for i, r in enumerate(rows)}, f"{f.where}.{name}")
    return [joint_angles(holder, str(i)) for i in range(n)]


def numbers(f: Fields, name: str, max_len: int = MAX_TRAJECTORY) -> list[float]:
    """At most ``max_len`` finite numbers."""
    values = f.list(name, max_len)
    probe = Fields({str(i): v for i, v in enumerate(values)}, f"{f.where}.{name}")
    return [probe.float(str(i)) for i in range(len(values))]


@dataclass(frozen=True)
class Trajectory:
    """Sampled execution: times (s from the start), commanded and measured angles, tilt (deg)."""

    t: list[float]
    commanded: list[list[float]]
    measured: list[list[float]]
    tilt: list[float]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_fields(cls, f: Fields) -> Trajectory:
        t = numbers(f, "t")
        tilt = numbers(f, "tilt")
        if len(tilt) != len(t):
            raise MessageError(f"{f.where}: field 'tilt' must have one value per time")
        return cls(t, _rows(f, "commanded", len(t)), _rows(f, "measured", len(t)), tilt)


@dataclass(frozen=True)
class Summary:
    """How well the robot followed the motion: RMS and largest tracking error (rad) over
    every joint and sample, each joint's RMS, the wall time played, the largest tilt; and
    what it cost the robot, per joint: the hottest its motor got (deg C), its largest
    motor current (A: NAOqi measures currents, not torques) and the current's integral
    (A s, the joint's load, which the ledger sums). Empty lists: not measured. And how
    far the ball went forward (m), where the robot's field measured it (the mock's; on a
    NAO the operator measures it): what the robot's adaptation learns from."""

    duration_s: float = 0.0
    samples: int = 0
    rms_error: float = 0.0
    max_error: float = 0.0
    joint_rms: list[float] = field(default_factory=list)
    max_tilt_deg: float = 0.0
    trajectory: Trajectory | None = None
    peak_temperature: list[float] = field(default_factory=list)
    peak_current: list[float] = field(default_factory=list)
    joint_load: list[float] = field(default_factory=list)
    ball_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["trajectory"] = None if self.trajectory is None else self.trajectory.to_dict()
        return d

    @classmethod
    def from_fields(cls, f: Fields) -> Summary:
        trajectory = f.data.get("trajectory", None)
        return cls(
            duration_s=f.float("duration_s", 0.0),
            samples=f.int("samples", 0),
            rms_error=f.float("rms_error", 0.0),
            max_error=f.float("max_error", 0.0),
            joint_rms=joint_angles(f, "joint_rms", allow_empty=True),
            max_tilt_deg=f.float("max_tilt_deg", 0.0, 180.0),
            trajectory=None if trajectory is None else Trajectory.from_fields(f.map("trajectory")),
            **{
                name: joint_angles(f, name, allow_empty=True) if f.optional(name) else []
                for name in ("peak_temperature", "peak_current", "joint_load")
            },
            ball_m=f.float_or_none("ball_m", -BALL_RANGE_M, BALL_RANGE_M),
        )
