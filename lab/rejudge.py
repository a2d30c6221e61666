"""A run's candidates judged again under another gate, in a copy of its store: the same
evolution, the same primary plays, robot executions and (if the gate's settle is the
same) study plays, and new verdicts, so that two gates can be compared on the same
candidates and the same evidence. The copy is a run of its own (another id), so that
both can be served at once. The original store is only read."""

from __future__ import annotations

import secrets
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evolver.gate.service import Gate
from evolver.gate.tables import Candidate, GateStore
from evolver.store import RunRecord, RunStore
from models.errors import InputError
from models.gate.lifecycle import PENDING
from models.gate.speeds import speed_text
from models.runconfig import RunConfig, differences
from models.vocab import CandidateState, RunState, Verdict
from models.wire.keys import RUN_PROGRESS

#: States a rejudge leaves as they are: an operator's rejection stands, and an execution
#: under way in the original belongs to it.
KEPT = (CandidateState.REJECTED, CandidateState.EXECUTING)
REJUDGED = "rejudged under another [gate]"


@dataclass(frozen=True)
class Copied:
    """What the copy changed: its run id, the gate's keys, and the study plays it dropped."""

    run_id: str
    gate_changes: list[str]
    studies_dropped: int


def finished_run(source: RunStore, otherwise: str) -> RunRecord:
    """The run of ``source`` if its evolution has finished; else InputError, ending in
    ``otherwise`` (what to do instead)."""
    record = source.run()
    if record is None:
        raise InputError(f"{source.path} holds no run")
    if record.state != RunState.FINISHED:
        raise InputError(
            f"run {record.id} in {source.path} is {record.state}, not finished: {otherwise}"
        )
    return record


def copy_for(source: RunStore, into: Path, config: RunConfig, actor: str) -> Copied:
    """Copy ``source`` to ``into`` with ``config``, which may differ from the run's only in
    its ``[gate]``: the candidates are the evolution's, and it is not run again. In the
    copy every candidate to judge again is already waiting for validation, its old trials
    and verdicts gone, before any is played: a rejudge that stops at any point after this
    leaves no old verdict beside new ones, and a served resume of the copy finishes it."""
    record = finished_run(
        source,
        "rejudge its candidates when its evolution has ended (a copy would go on evolving "
        "if resumed)",
    )
    if not GateStore(source).all():
        raise InputError(f"run {record.id} has no candidates to rejudge")
    stored = RunConfig.from_dict(record.config)
    old, new = stored.to_file_dict(), config.to_file_dict()
    changes = differences(old, new)
    other = [d for d in changes if not d.startswith("gate.")]
    if other:
        raise InputError(
            f"a rejudge changes only [gate]; the config differs from run {record.id}'s in: "
            + "; ".join(other)
        )
    if not changes:
        raise InputError(f"the config's [gate] is run {record.id}'s own: nothing to rejudge")
    run_id = f"{record.id}-rejudged-{secrets.token_hex(2)}"
    RUN_PROGRESS.build(run=run_id)  # the id must be a valid key chunk
    source.copy_to(into)
    with RunStore(into) as copy:
        why = {"from": str(source.path), "changes": changes}
        copy.replace_run(run_id, new, config.config_id(), actor, why)
        gate = GateStore(copy)
        dropped = 0
        if stored.gate.settle_s != config.gate.settle_s:
            dropped = gate.clear_studies()
        for c in gate.all():
            if c.state in KEPT:
                continue
            if c.state not in PENDING:
                gate.transition(
                    c.id, CandidateState.VALIDATING, REJUDGED, actor, clear_verdict=True
                )
            gate.clear_trials(c.id)
    return Copied(run_id, changes, dropped)


def rejudge_all(
    gate: Gate, actor: str, progress: Callable[[int, int], None] | None = None
) -> list[Candidate]:
    """Validate every candidate :func:`copy_for` left waiting; returns those it kept as
    they were."""
    candidates = gate.candidates.all()
    todo = [c for c in candidates if c.state in PENDING]
    for n, c in enumerate(todo):
        gate.validate(c.id, actor)
        if progress is not None:
            progress(n + 1, len(todo))
    return [c for c in candidates if c.state in KEPT]


def validated_per_speed(store: GateStore) -> dict[float, list[str]]:
    """The candidates validated at each judged speed, of those a rejudge judges again
    (the kept ones would carry the old gate's verdicts into the new gate's figures)."""
    out: dict[float, list[str]] = {}
    for c in store.all():
        if c.state in KEPT:
            continue
        for v in store.speeds(c.id):
            out.setdefault(v.speed, [])
            if v.verdict == Verdict.VALIDATED:
                out[v.speed].append(c.id)
    return out


def comparison(before: dict[float, list[str]], after: dict[float, list[str]]) -> dict[str, Any]:
    """Per speed: validated before and after (None: that gate did not judge the speed),
    and which candidates passed or lost it."""
    return {
        "speeds": [
            {
                "speed": s,
                "before": len(before[s]) if s in before else None,
                "after": len(after[s]) if s in after else None,
                "gained": sorted(set(after.get(s, [])) - set(before.get(s, []))),
                "lost": sorted(set(before.get(s, [])) - set(after.get(s, []))),
            }
            for s in sorted(set(before) | set(after))
        ]
    }


def comparison_text(result: dict[str, Any]) -> str:
    lines = []
    for s in result["speeds"]:
        moved = [f"+{c}" for c in s["gained"]] + [f"-{c}" for c in s["lost"]]
        lines.append(
            f"  speed {speed_text(s['speed']):<5} validated {_count(s['before']):>3} -> "
            f"{_count(s['after']):<12}" + (f"  {' '.join(moved)}" if moved else "")
        )
    return "\n".join(lines)


def _count(n: int | None) -> str:
    return "not judged" if n is None else str(n)
