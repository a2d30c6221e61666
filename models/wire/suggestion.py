"""The next play for one robot, asked of the evolver on ``dualsim/run/<run>/gate/suggest``
(a query) with a ``suggest_request`` ``{"robot", "speed" (0: the first step of the
gate's ramp), "budget"}``, answered with a ``suggestion`` (or an ``error``)::

    {"robot", "speed", "pool": kicks validated at the speed and open on the robot's ramp,
     "plays": the robot's measured plays at the speed, "stop": bool, "why": str,
     "candidate": the next play (go) or the kept kick (stop; "" if none),
     "travel_m", "low_m", "high_m": its predicted ball travel and 95 % interval,
     "p_fall": the upper 90 % bound of its P(fall),
     "best_measured_m", "best_predicted_m": float | None}

``dualsim-gate suggest`` prints the same object. The model is
:mod:`models.adaptation` (docs/design.md, "Adaptation on the robot").

A NAO measures no ball: its operator does, and tells the evolver on
``dualsim/run/<run>/gate/measure`` with a ``measurement`` ``{"robot", "execution",
"ball_m", "operator"}``, answered with the same message as stored (or an ``error``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from models.adaptation.suggest import BUDGET, Suggestion
from models.wire.codec import MessageError, pack, unpack
from models.wire.tracking import BALL_RANGE_M

#: The gate verbs the evolver suggests on and takes a measured ball travel on.
SUGGEST_VERB = "suggest"
MEASURE_VERB = "measure"


@dataclass(frozen=True)
class SuggestRequest:
    robot: str
    #: 0: the first step of the gate's ramp.
    speed: float = 0.0
    budget: int = BUDGET

    def encode(self) -> bytes:
        return pack("suggest_request", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> SuggestRequest:
        f = unpack(payload, "suggest_request")
        robot = f.str("robot", 200)
        if not robot:
            raise MessageError("suggest_request: field 'robot' must name a robot")
        return cls(
            robot=robot,
            speed=f.float("speed", 0.0, 1.0) if f.optional("speed") else 0.0,
            budget=f.int("budget", 1, 1000) if f.optional("budget") else BUDGET,
        )


@dataclass(frozen=True)
class Measurement:
    """How far the ball went forward (m) in one execution on a robot, measured by hand."""

    robot: str
    execution: str
    ball_m: float
    operator: str = "operator"

    def encode(self) -> bytes:
        return pack("measurement", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> Measurement:
        f = unpack(payload, "measurement")
        return cls(
            robot=f.str("robot", 200),
            execution=f.str("execution", 200),
            ball_m=f.float("ball_m", -BALL_RANGE_M, BALL_RANGE_M),
            operator=f.str("operator", 200) if f.optional("operator") else "operator",
        )


@dataclass(frozen=True)
class SuggestReply:
    robot: str
    speed: float
    pool: int
    plays: int
    stop: bool
    why: str
    candidate: str = ""
    travel_m: float | None = None
    low_m: float | None = None
    high_m: float | None = None
    p_fall: float | None = None
    best_measured_m: float | None = None
    best_predicted_m: float | None = None

    @classmethod
    def of(cls, robot: str, speed: float, pool: int, s: Suggestion) -> SuggestReply:
        p = s.pick
        low, high = (None, None) if p is None else p.interval_m
        return cls(
            robot=robot,
            speed=speed,
            pool=pool,
            plays=s.plays,
            stop=s.stop,
            why=s.why,
            candidate="" if p is None else p.candidate,
            travel_m=None if p is None else p.travel_m,
            low_m=low,
            high_m=high,
            p_fall=None if p is None else p.p_fall_upper,
            best_measured_m=s.best_measured_m,
            best_predicted_m=s.best_predicted_m,
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def encode(self) -> bytes:
        return pack("suggestion", self.to_dict())

    @classmethod
    def decode(cls, payload: bytes | None) -> SuggestReply:
        f = unpack(payload, "suggestion")
        return cls(
            robot=f.str("robot", 200),
            speed=f.float("speed", 0.0, 1.0),
            pool=f.int("pool", 0),
            plays=f.int("plays", 0),
            stop=f.bool("stop"),
            why=f.str("why", 1000),
            candidate=f.str("candidate", 200),
            **{
                name: f.float_or_none(name, -BALL_RANGE_M, BALL_RANGE_M)
                for name in ("travel_m", "low_m", "high_m", "best_measured_m", "best_predicted_m")
            },
            p_fall=f.float_or_none("p_fall", 0.0, 1.0),
        )

    def text(self) -> str:
        """One line for the operator."""
        plays = f"{self.plays} play{'' if self.plays == 1 else 's'}"
        head = f"{self.robot} at speed {self.speed:g}: {plays}, pool of {self.pool}"
        if self.stop:
            kept = f"; keep {self.candidate}" if self.candidate else ""
            return f"{head}: stop ({self.why}){kept}"
        return (
            f"{head}: play {self.candidate}: predicted {self.travel_m:.2f} m "
            f"[{self.low_m:.2f}, {self.high_m:.2f}], P(fall) under {self.p_fall:.0%}"
        )
