"""What in a reality refuses the run's kicks: every candidate played on the reality as it
is and on each of its ablations (:mod:`models.task.ablation`), each play judged by the
study's own definition of a transfer. The plays are not stored: an ablation is no
reality of the fleet, and the study table and the predictor learn only from those."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from evolver.gate.service import Gate
from evolver.pool.scheduler import WorkerPool
from lab.study import Play, Rate, definition, judge, play
from models.errors import InputError
from models.gate.speeds import speed_text
from models.task.ablation import Ablation
from models.vocab import KickOutcome, Verdict


def check(gate: Gate, speeds: Sequence[float]) -> None:
    """Refuse what could only give an empty table: a run without candidates, a speed the
    gate does not judge (the plays are set against its verdicts there)."""
    judged = gate.config.gate.speeds
    for s in speeds:
        if s not in judged:
            said = ", ".join(speed_text(j) for j in judged)
            raise InputError(f"--speed {s:g}: the gate judges only {said}")
    if not gate.candidates.all():
        raise InputError("the run has no candidates to play")


def run_ablation(
    gate: Gate,
    pools: dict[str, WorkerPool],
    ablations: Sequence[Ablation],
    speeds: Sequence[float],
    repeats: int,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Play, judge and count: per ablation and speed, the transfers of every judged
    candidate and of those the gate validated at that speed (:func:`check` them first,
    before starting workers)."""
    rows = play(gate, pools, [a.reality for a in ablations], speeds, repeats, progress)
    plays, unjudged = judge(gate.candidates, rows)
    whole = ablations[0].reality
    return {
        "reality": whole.name,
        "engine": whole.engine,
        "repeats": repeats,
        "definition": definition(),
        "variants": [
            _variant(a, s, [p for p in plays if (p.reality, p.speed) == (a.reality.name, s)])
            for a in ablations
            for s in speeds
        ],
        "unjudged_episodes": unjudged,
    }


def _rate(plays: list[Play]) -> Rate:
    return Rate(sum(p.outcome == KickOutcome.TRANSFERRED for p in plays), len(plays))


def _variant(a: Ablation, speed: float, plays: list[Play]) -> dict[str, Any]:
    validated = [p for p in plays if p.verdict == Verdict.VALIDATED]
    return {
        "label": a.label,
        "left_out": list(a.left_out),
        "speed": speed,
        "all": _rate(plays).to_dict(),
        "validated": _rate(validated).to_dict(),
        "plays": [
            {"candidate": p.candidate, "outcome": p.outcome, "ball_dx": p.ball_dx} for p in plays
        ],
    }


def format_ablation(result: dict[str, Any]) -> str:
    """The ablation for a terminal: per speed, each variant's transfers and their change
    from the reality as it is."""
    head = f"  {'':<40}{'speed':>6}  {'every judged candidate':<32}  validated at that speed"
    n = result["repeats"]
    lines = [
        f"ablation of {result['reality']} ({result['engine']}), {n} play{'s' if n > 1 else ''} "
        "of each judged candidate: the transfers with one difference left out of the file "
        "(so the model's own, or the format's default)",
        result["definition"],
        "",
        head,
    ]
    whole = {v["speed"]: v for v in result["variants"] if not v["left_out"]}
    for v in sorted(result["variants"], key=lambda v: v["speed"]):
        base = whole[v["speed"]]
        cells = "  ".join(
            f"{Rate(v[g]['hits'], v[g]['total']).text():<26}"
            f"{_change(v[g]['hits'] - base[g]['hits'], bool(v['left_out'])):>6}"
            for g in ("all", "validated")
        )
        lines.append(f"  {v['label']:<40}{speed_text(v['speed']):>6}  {cells}".rstrip())
    if result["unjudged_episodes"]:
        lines.append(
            f"  ({result['unjudged_episodes']} plays of candidates the gate has not judged yet "
            "are left out)"
        )
    return "\n".join(lines)


def _change(delta: int, shown: bool) -> str:
    return f"{delta:+d}" if shown else ""
