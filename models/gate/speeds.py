"""Verdicts per speed: a motion validated at one speed says nothing of another (a kick
that balances by its own momentum at full speed can tip over when slowed), so the gate
judges each speed it may be asked for, and a ticket is signed only for a validated one."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from models.checks import number, text
from models.errors import InputError
from models.gate.lifecycle import GateError
from models.vocab import VERDICTS, Verdict

#: Speeds of a request, a verdict, an execution and a study are the same floats: closer
#: than this, they are one speed (never ``==`` on them).
SAME_SPEED = 1e-9
#: Verdicts from best to worst: the candidate's is its best speed's.
RANK = (Verdict.VALIDATED, Verdict.MARGINAL, Verdict.UNSTABLE)


@dataclass(frozen=True)
class SpeedVerdict:
    """The gate's verdict at one speed, why, the fitness the trials had to hold there,
    and how far the last stage's engine, unperturbed, moved the ball: a robot must reach
    half of that for the motion to count as transferred at this speed
    (docs/reference/gate.md, "What transferred means")."""

    speed: float
    verdict: Verdict
    reason: str = ""
    reference_fitness: float = 0.0
    predicted_ball_dx: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SpeedVerdict:
        verdict = data.get("verdict")
        if verdict not in VERDICTS:
            raise InputError(f"speed verdict: {verdict!r} is not one of {VERDICTS}")
        return cls(
            speed=number("speed verdict speed", data.get("speed"), 1e-3, 1.0),
            verdict=Verdict(verdict),
            reason=text("speed verdict reason", data.get("reason", "")),
            reference_fitness=number(
                "speed verdict reference_fitness", data.get("reference_fitness"), -1e9, 1e9
            ),
            predicted_ball_dx=number(
                "speed verdict predicted_ball_dx", data.get("predicted_ball_dx"), -1e3, 1e3
            ),
        )


def speed_text(speed: float) -> str:
    return f"{speed:g}"


def same_speed(a: float, b: float) -> bool:
    return abs(a - b) < SAME_SPEED


def at_speed(verdicts: Sequence[SpeedVerdict], speed: float) -> SpeedVerdict | None:
    """The verdict at ``speed`` (None: the gate gave none there)."""
    return next((v for v in verdicts if same_speed(v.speed, speed)), None)


def summary(verdicts: Sequence[SpeedVerdict]) -> tuple[Verdict, str]:
    """The candidate's verdict (its best speed's) and a reason naming every speed."""
    if not verdicts:
        raise InputError("no speed verdicts to sum up")
    best = min((v.verdict for v in verdicts), key=RANK.index)
    passed = [speed_text(v.speed) for v in verdicts if v.verdict == Verdict.VALIDATED]
    parts = [f"validated at {', '.join(passed)}"] if passed else []
    parts += [
        f"{speed_text(v.speed)}: {v.verdict} ({v.reason})"
        for v in sorted(verdicts, key=lambda v: v.speed)
        if v.verdict != Verdict.VALIDATED
    ]
    return best, "; ".join(parts)


def refuse_speed(verdicts: Sequence[SpeedVerdict], speed: float) -> None:
    """Raise GateError unless ``speed`` is one the gate validated, saying which are."""
    at = at_speed(verdicts, speed)
    if at is not None and at.verdict == Verdict.VALIDATED:
        return
    passed = ", ".join(speed_text(v.speed) for v in verdicts if v.verdict == Verdict.VALIDATED)
    known = f"validated at {passed}" if passed else "validated at no speed"
    if at is None:
        why = "was not validated" if verdicts else "has no verdict per speed (revalidate it)"
        raise GateError(f"speed {speed_text(speed)} {why}: the candidate is {known}")
    raise GateError(
        f"speed {speed_text(speed)} is {at.verdict} ({at.reason}): the candidate is {known}"
    )
