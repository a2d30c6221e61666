"""The gate's tables in Markdown: candidates per verdict, the reality study's transfer
rates per reality and speed, verdict against outcome on the mock robot and the NAO, and
one reality-gap sheet per candidate."""

from __future__ import annotations

from collections import Counter

from evolver.gate.tables import Candidate, GateStore
from lab.study import study_table
from models.vocab import FINAL_EXECUTION_STATES, KICK_OUTCOMES, VERDICTS, ExecutionState, Target

#: Best first, as the paper's table lists them.
VERDICTS_BEST_FIRST = tuple(reversed(VERDICTS))


def _rate(hits: int, total: int) -> str:
    return f"{hits}/{total} ({hits / total:.0%})" if total else "0/0"


def _interval(r: dict) -> str:
    if not r["total"]:
        return "0/0"
    lo, hi = r["ci95"]
    return f"{_rate(r['hits'], r['total'])} [{lo:.0%}, {hi:.0%}]"


def gate_table(store: GateStore) -> str:
    candidates = store.all()
    verdicts = Counter(c.verdict or "not yet judged" for c in candidates)
    lines = ["| verdict | candidates |", "|---|---|"]
    lines += [f"| {v} | {verdicts.get(v, 0)} |" for v in (*VERDICTS_BEST_FIRST, "not yet judged")]
    by_id = {c.id: c for c in candidates}
    study = study_table(store)
    if study["rows"]:
        lines += ["", f"**Reality study** (in silico; {study['definition']})", ""]
        lines += [
            "| reality | speed | validated transfer | rejected transfer | lift |",
            "|---|---|---|---|---|",
        ]
        for label, cells in (("all", study["pooled"]), (None, study["per_reality"])):
            for p in cells:
                lines.append(
                    f"| {label or p['reality']} | {p['speed']:g} | {_interval(p['validated'])} "
                    f"| {_interval(p['rejected'])} | "
                    + ("-" if p["lift"] is None else f"{p['lift']:.1f}x")
                    + " |"
                )
        lines += ["", "| reality | speed | verdict | " + " | ".join(KICK_OUTCOMES) + " |"]
        lines.append("|---|---|---|" + "---|" * len(KICK_OUTCOMES))
        lines += [
            f"| {r['reality']} | {r['speed']:g} | {r['verdict']} | "
            + " | ".join(str(r[o]) for o in KICK_OUTCOMES)
            + " |"
            for r in study["rows"]
        ]
    for target, name in ((Target.MOCK, "mock robot"), (Target.NAO, "NAO")):
        rows = [
            (by_id[cid], str(e.state))
            for cid in by_id
            for e in store.executions(cid)
            if e.target == target and e.state in FINAL_EXECUTION_STATES
        ]
        lines += ["", f"**{name}** (each execution)", ""]
        if not rows:
            lines.append("no executions yet")
            continue
        lines += [
            "| verdict | " + " | ".join(FINAL_EXECUTION_STATES) + " | transfer rate |",
            "|---|" + "---|" * (len(FINAL_EXECUTION_STATES) + 1),
        ]
        lines += _rows(rows, FINAL_EXECUTION_STATES, ExecutionState.TRANSFERRED)
    return "\n".join(lines) + "\n"


def _rows(rows: list[tuple[Candidate, str]], outcomes: tuple[str, ...], good: str) -> list[str]:
    out = []
    for v in VERDICTS_BEST_FIRST:
        counts = Counter(o for c, o in rows if c.verdict == v)
        total = sum(counts.values())
        out.append(
            f"| {v} | "
            + " | ".join(str(counts.get(o, 0)) for o in outcomes)
            + f" | {_rate(counts.get(good, 0), total)} |"
        )
    return out


def candidate_sheet(store: GateStore, c: Candidate, primary_engine: str) -> str:
    """Fitness and time upright in each engine and trial, and the tracking error of each
    execution: the candidate's reality gap on one page."""
    lines = [
        f"# Candidate {c.id}",
        "",
        f"Generation {c.generation}; state {c.state}; verdict {c.verdict or 'none'}"
        + (f" ({c.reason})" if c.reason else ""),
        "",
        "| where | trial | fitness | upright (s) | fell | ball forward (m) | max tilt (deg) |",
        "|---|---|---|---|---|---|---|",
        f"| {primary_engine} (primary) | - | {c.fitness:.0f} | | | | |",
    ]
    for t in store.trials(c.id):
        e = t.episode
        lines.append(
            f"| {t.engine} (stage {t.stage + 1}) at {t.speed:g} | {t.trial} | {e.fitness:.0f} "
            f"| {e.upright_time:.2f} | {'yes' if e.fell else 'no'} | {e.ball_dx:+.2f} "
            f"| {e.max_tilt:.0f} |"
        )
    for row in store.studies():
        if row.candidate == c.id:
            e = row.episode
            lines.append(
                f"| {row.reality} at {row.speed:g} | {row.repeat + 1} | {e.fitness:.0f} "
                f"| {e.upright_time:.2f} | {'yes' if e.fell else 'no'} | {e.ball_dx:+.2f} "
                f"| {e.max_tilt:.0f} |"
            )
    executions = store.executions(c.id)
    if executions:
        lines += [
            "",
            "| execution | robot | speed | outcome | tracking RMS (rad) | max error (rad) |"
            " max tilt (deg) |",
            "|---|---|---|---|---|---|---|",
        ]
        for x in executions:
            s = x.summary
            lines.append(
                f"| {x.id} | {x.robot} ({x.target}) | {x.speed:.2f} | {x.state} "
                f"| {s.rms_error:.4f} | {s.max_error:.4f} | {s.max_tilt_deg:.0f} |"
            )
    return "\n".join(lines) + "\n"
