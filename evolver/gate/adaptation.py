"""A robot's next play, from the run's store (docs/design.md, "Adaptation on the robot").

The pool is every candidate validated at the speed, not rejected, whose speed ramp on the
robot is open there, with its behaviour descriptor (its play in the nominal world by the
primary engine, where the repertoire places it) and the gate's predicted ball travel as
the prior. The plays are the robot's own finished executions of pool kicks at that speed:
a fall counts (as no travel), a play that did not fall counts once its ball travel was
measured (the mock's field measures it; on a NAO its operator does, :func:`measure`).
The same answer is served on Zenoh by the evolver and printed by ``dualsim-gate
suggest``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict

from evolver.gate.service import Gate
from evolver.gate.tables import Candidate
from evolver.search.evolution import NOMINAL, playback_settings_id
from evolver.store import EvalKey
from models.adaptation.pool import Kick, Play
from models.adaptation.suggest import suggest
from models.errors import InputError
from models.gate.speeds import at_speed, same_speed, speed_text
from models.repertoire.descriptors import descriptor
from models.vocab import CandidateState, ExecutionState, Verdict
from models.wire.candidates import robot_ramp
from models.wire.suggestion import Measurement, SuggestReply, SuggestRequest


def adaptation_speed(gate: Gate, asked: float) -> float:
    """The speed asked (one the gate judges), or the first step of the gate's ramp."""
    speeds = gate.config.gate.speeds
    if not asked:
        return (gate.config.gate.ramp or tuple(sorted(speeds)))[0]
    if not any(same_speed(asked, s) for s in speeds):
        judged = ", ".join(speed_text(s) for s in sorted(speeds))
        raise InputError(f"speed {speed_text(asked)}: the gate judges only {judged}")
    return asked


def _descriptors(
    gate: Gate, candidates: Sequence[Candidate]
) -> dict[str, tuple[float, float, float]]:
    """Each candidate's descriptor, from its nominal play by the primary engine."""
    config = gate.config
    settings, nominal = playback_settings_id(config), NOMINAL.scenario_id()
    keys = {c.id: EvalKey(c.motion_hash, config.engine, settings, nominal) for c in candidates}
    found = gate.candidates.store.cached(keys.values())
    places = {cid: descriptor(found[k]) for cid, k in keys.items() if k in found}
    return {cid: place for cid, place in places.items() if place is not None}


def pool(gate: Gate, robot: str, speed: float) -> list[Kick]:
    """The kicks the robot may be offered at ``speed``, oldest candidate first."""
    store, ramp = gate.candidates, gate.config.gate.ramp
    open_here: list[tuple[Candidate, float]] = []
    for c in store.all():
        if c.state == CandidateState.REJECTED:
            continue
        verdicts = store.speeds(c.id)
        at = at_speed(verdicts, speed)
        if at is None or at.verdict != Verdict.VALIDATED:
            continue
        position = robot_ramp(ramp, verdicts, store.executions(c.id), robot)
        if position is None or position.allows(speed):
            open_here.append((c, at.predicted_ball_dx))
    places = _descriptors(gate, [c for c, _ in open_here])
    return [Kick(c.id, places[c.id], prior) for c, prior in open_here if c.id in places]


def plays(gate: Gate, robot: str, speed: float, kicks: Sequence[Kick]) -> list[Play]:
    """The robot's measured plays of pool kicks at ``speed``, oldest first."""
    in_pool = {k.candidate for k in kicks}
    out = []
    for x in gate.candidates.robot_executions(robot):
        r = x.record
        if x.candidate not in in_pool or not same_speed(r.speed, speed):
            continue
        fell = r.state == ExecutionState.FELL
        if fell or (r.state == ExecutionState.TRANSFERRED and r.summary.ball_m is not None):
            out.append(Play(x.candidate, r.summary.ball_m or 0.0, fell))
    return out


def measure(gate: Gate, m: Measurement) -> Measurement:
    """Store the ball travel an operator measured for one of the robot's plays."""
    gate.candidates.put_ball(m.execution, m.robot, m.ball_m)
    gate.candidates.store.audit(m.operator, "measure", asdict(m))
    return m


def suggestion(gate: Gate, request: SuggestRequest) -> SuggestReply:
    """The next play for the robot, or stop and why; InputError if it has no pool."""
    speed = adaptation_speed(gate, request.speed)
    kicks = pool(gate, request.robot, speed)
    if not kicks:
        raise InputError(
            f"no kick for {request.robot} at speed {speed_text(speed)}: none is validated "
            "there and open on its speed ramp (see dualsim-gate list)"
        )
    done = plays(gate, request.robot, speed, kicks)
    return SuggestReply.of(request.robot, speed, len(kicks), suggest(kicks, done, request.budget))
