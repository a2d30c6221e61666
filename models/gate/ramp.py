"""The speed ramp per robot: a candidate's first ticket for a robot is at the ramp's
first validated speed; the next step opens only after a transferred outcome at the step
below it on that robot, and a fall sends it back a step (the paper ran every motion
slowed first; operators then speed up step by step).

The ramp is pure: it is worked out from the gate's ramp, the candidate's validated
speeds and the candidate's executions on the robot, in the order they started. The
evolver refuses a ticket above it and the console offers only what it allows, both
through :func:`position`. A ticket bound to no robot is only ever for the first step.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from models.gate.speeds import speed_text
from models.vocab import ExecutionState

_EPS = 1e-9


@dataclass(frozen=True)
class RampPosition:
    """Where a candidate stands on one robot's ramp."""

    #: The ramp's speeds the gate validated, slowest first (the steps).
    steps: tuple[float, ...]
    #: Index of the highest step open now (-1: no step, the candidate has none;
    #: ``len(steps)``: every step passed, the top one included).
    at: int
    #: Why it stands there, for the operator ("transferred at 0.25", "fell at 0.5", ...).
    why: str
    #: Every speed of the gate's ramp, the steps and those the gate did not validate.
    ramp: tuple[float, ...] = ()

    @property
    def cap(self) -> float | None:
        """The fastest speed a ticket may carry for this robot (None: nothing open)."""
        return self.steps[min(self.at, len(self.steps) - 1)] if self.at >= 0 else None

    def allows(self, speed: float) -> bool:
        cap = self.cap
        return cap is not None and speed <= cap + _EPS

    def next_step(self) -> float | None:
        return self.steps[self.at + 1] if 0 <= self.at < len(self.steps) - 1 else None

    def text(self) -> str:
        """``0.25 passed · 0.5 open · 1 closed (transferred at 0.25)``; a ramp speed the
        gate did not validate for the candidate reads ``not validated``."""
        if not self.steps:
            return "no ramp step is validated"
        parts = []
        for s in self.ramp or self.steps:
            i = _index(self.steps, s)
            if i is None:
                mark = "not validated"
            else:
                mark = "passed" if i < self.at else "open" if i == self.at else "closed"
            parts.append(f"{speed_text(s)} {mark}")
        return " · ".join(parts) + (f" ({self.why})" if self.why else "")


def _index(steps: Sequence[float], speed: float) -> int | None:
    return next((i for i, s in enumerate(steps) if abs(s - speed) < _EPS), None)


def _step_of(steps: Sequence[float], speed: float) -> int:
    """The step a speed counts for: the highest step at or below it (-1: below them all)."""
    return max((i for i, s in enumerate(steps) if s <= speed + _EPS), default=-1)


def position(
    ramp: Sequence[float],
    validated: Iterable[float],
    outcomes: Iterable[tuple[float, str]],
) -> RampPosition | None:
    """The candidate's place on a robot's ramp from its executions there, ``(speed,
    state)`` oldest first; None when there is no ramp (every validated speed is open)."""
    if not ramp:
        return None
    passed = sorted(validated)
    steps = tuple(s for s in sorted(ramp) if _index(passed, s) is not None)
    at, why = (0, "") if steps else (-1, "")
    for speed, state in outcomes:
        i = _step_of(steps, speed)
        if i < 0:
            continue
        if state == ExecutionState.TRANSFERRED and i == at:
            at, why = i + 1, f"transferred at {speed_text(speed)}"
        elif state == ExecutionState.FELL:
            at, why = max(0, min(at, i) - 1), f"fell at {speed_text(speed)}"
    return RampPosition(steps, at, why, tuple(sorted(ramp)))


def refusal(pos: RampPosition | None, speed: float, robot: str) -> str | None:
    """Why a ticket at ``speed`` for ``robot`` ("" = any robot) is refused, or None."""
    if pos is None:
        return None
    if not pos.steps:
        return "no speed of the ramp is validated for this candidate"
    if not robot and speed > pos.steps[0] + _EPS:
        return (
            f"speed {speed_text(speed)} is above the ramp's first step "
            f"{speed_text(pos.steps[0])}: name the robot (its ramp decides higher speeds)"
        )
    if pos.allows(speed):
        return None
    return (
        f"speed {speed_text(speed)} is not yet open on {robot}'s ramp "
        f"({pos.text()}): run it at {speed_text(pos.cap or pos.steps[0])} first and let it transfer"
    )
