"""``dualsim-lab predictor``: fit the transfer predictor on every outcome of one or more
run stores, cross-validate it, and keep it, versioned, in the first store
(:class:`evolver.gate.predictor_store.ModelStore`), where a gate with a predictor stage
and ``dualsim-gate list --robot`` apply it. The caller holds the first store's owner
lock: a store an evolver is serving has one writer, and this is not it."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Any

from evolver.gate.features import samples
from evolver.gate.predictor_store import ModelStore
from evolver.gate.tables import GateStore
from lab.predictor import by_reality, by_run, calibration_text, figures_text, fit, split
from lab.robot_offset import by_reality_after

#: Fewer of a robot's outcomes than :data:`lab.robot_offset.REVEALED`, reported beside
#: them: what half a morning's plays teach.
FEW = 5


def train(
    named: Sequence[tuple[str, GateStore]], held_out: Collection[str] = ()
) -> tuple[int, dict[str, Any]]:
    """Fit the predictor on every outcome of the named stores, cross-validate it by
    reality (and by run, given two stores or more; and trained without the ``held_out``
    realities, judged on them, when some are named), and keep it, versioned, in the
    first store. Returns the version and the report."""
    rows = [s for name, store in named for s in samples(store, name)]
    model = fit(rows)
    realities = sorted({s.reality for s in rows})
    trained_on = {
        "rows": len(rows),
        "stores": [name for name, _ in named],
        "realities": realities,
        "candidates": len({(s.store, s.candidate) for s in rows}),
    }
    metrics: dict[str, Any] = {
        "by_reality": by_reality(rows),
        "by_reality_after_robot_outcomes": by_reality_after(rows),
        "by_reality_after_few_robot_outcomes": by_reality_after(rows, FEW),
    }
    if len(named) >= 2:
        metrics["by_run"] = by_run(rows)
    if held_out:
        metrics["held_out_realities"] = split(
            [s for s in rows if s.reality not in held_out],
            [s for s in rows if s.reality in held_out],
        ) | {"realities": sorted(set(held_out) & set(realities))}
    version = ModelStore(named[0][1].store).put(model, trained_on, metrics)
    report = {"version": version, "trained_on": trained_on, "metrics": metrics}
    return version, report | {"model": model.to_dict()}


def report_text(report: dict[str, Any], hold_out: Sequence[str]) -> list[str]:
    """The fit's report as an operator reads it: what it was trained on, then each
    cross-validation's figures and the calibration by reality."""
    t, m = report["trained_on"], report["metrics"]
    lines = [
        f"predictor v{report['version']} in {t['stores'][0]}: {t['rows']} outcomes of "
        f"{t['candidates']} candidates on {len(t['realities'])} realities, from "
        f"{len(t['stores'])} store(s)",
        f"by reality: {figures_text(m['by_reality'])}",
    ]
    for key in ("by_reality_after_few_robot_outcomes", "by_reality_after_robot_outcomes"):
        after = m[key]
        lines.append(
            f"by reality, then {after['revealed']} of the held-out reality's outcomes "
            f"learnt: {figures_text(after)}"
        )
    if "by_run" in m:
        lines.append(
            f"by run (candidates of the training runs left out): {figures_text(m['by_run'])}"
        )
    if "held_out_realities" in m:
        lines.append(
            f"trained without {', '.join(hold_out)}: {figures_text(m['held_out_realities'])}"
        )
    lines.append("calibration by reality (held-out p, observed transfer rate):")
    return lines + calibration_text(m["by_reality"])
