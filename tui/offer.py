"""What the console offers the operator for the selected candidate on the target robot:
the speeds it may be run at, its place on the robot's speed ramp, and why a chosen speed
is not on offer. Pure functions of the pictures (:mod:`tui.model`), so the keys that step
the speed and the checks before an approval read one rule."""

from __future__ import annotations

from models.wire.candidates import CandidateView
from tui.model import RobotPicture, RunPicture


def top_speed(run: RunPicture, robot: RobotPicture | None) -> float:
    """The highest speed on offer: the gate's maximum, and the target bridge's."""
    bridge = robot.state.max_speed if robot is not None and robot.state is not None else 1.0
    return min(run.max_speed, bridge)


def offered(
    view: CandidateView | None, run: RunPicture, target: str, top: float
) -> tuple[float, ...]:
    """The speeds ``view`` may be run at on ``target``: validated, open on the robot's
    speed ramp, and at most ``top``."""
    if view is None:
        return ()
    ramp = view.ramp_position(run.ramp, target)
    return tuple(
        s for s in view.validated_speeds() if s <= top and (ramp is None or ramp.allows(s))
    )


def ramp_text(view: CandidateView | None, run: RunPicture, target: str) -> str:
    """Where ``view`` stands on ``target``'s speed ramp ("": no ramp, or nothing on it
    validated, which "none offered" says already)."""
    ramp = view.ramp_position(run.ramp, target) if view is not None else None
    if ramp is None or not ramp.steps or not target:
        return ""
    return f"ramp on {target}: {ramp.text()}"


def step(choices: tuple[float, ...], speed: float, direction: int) -> float:
    """The next speed of ``choices`` (slowest first) up (``direction`` > 0) or down from
    ``speed``, staying at the end reached."""
    if direction > 0:
        return next((s for s in choices if s > speed), choices[-1])
    return next((s for s in reversed(choices) if s < speed), choices[0])


def refusal(cid: str, view: CandidateView | None, speed: float, on_offer: tuple[float, ...],
            top: float) -> str:  # fmt: skip
    """Why ``speed`` is not on offer for ``cid`` (``on_offer`` its speeds that are)."""
    validated = view is not None and speed in view.validated_speeds()
    why = "not open on this robot's speed ramp" if validated else "not validated"
    if on_offer:
        text = ", ".join(f"{s:g}" for s in on_offer)
        return f"{cid} is {why} at speed {speed:g}: choose {text} (- +)"
    return f"{cid} is validated at no speed this robot may run (maximum {top:g})"
