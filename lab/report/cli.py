"""``dualsim-lab report``: a run's summary from its store; ``--json`` is the stable interface."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path
from typing import Any

from evolver.gate.tables import GateStore
from evolver.store import RunStore
from lab.report.figures import fitness_figure, restriction_figure
from lab.report.gate_tables import candidate_sheet, gate_table
from models.errors import InputError
from models.runconfig import RunConfig
from runtime.cli import run_command

PROG = "dualsim-lab report"
DESCRIPTION = (
    "Summarise dualsim run stores: a JSON summary (--json), or with --out DIR the figures "
    "(fitness.png, restriction.png), the gate table (gate.md) and one reality-gap sheet per "
    "candidate."
)


def summary(store: RunStore) -> dict[str, Any]:
    record = store.run()
    if record is None:
        raise InputError(f"{store.path} holds no run")
    generations = store.generations()
    best = max(generations, key=lambda g: g.best, default=None)
    return {
        "run": record.id,
        "state": record.state,
        "config": RunConfig.from_dict(record.config).to_dict(),
        "settings": record.settings,
        "settings_id": record.settings_id,
        "generations": [
            {k: v for k, v in g.to_dict().items() if k != "finished"} for g in generations
        ],
        "best": None
        if best is None
        else {"generation": best.generation, "fitness": best.best, "genome": best.best_genome},
        "evaluations_stored": store.count_evaluations(),
    }


def write_report(stores: list[RunStore], out: Path) -> str:
    """Figures, the gate table and one sheet per candidate of the first store, in ``out``;
    returns the gate table. Several stores are averaged in the fitness figure."""
    out.mkdir(parents=True, exist_ok=True)
    runs = [summary(s) for s in stores]
    (out / "summary.json").write_text(json.dumps(runs[0], indent=1) + "\n")
    fitness_figure(runs, out / "fitness.png")
    restriction_figure(runs, out / "restriction.png")
    gates = GateStore(stores[0])
    table = gate_table(gates)
    (out / "gate.md").write_text(f"# The gate: run {runs[0]['run']}\n\n{table}")
    sheets = out / "candidates"
    sheets.mkdir(exist_ok=True)
    candidates = gates.all()
    for i, c in enumerate(candidates, 1):
        (sheets / f"{c.id}.md").write_text(candidate_sheet(gates, c, runs[0]["config"]["engine"]))
        _progress(i, len(candidates), "candidate sheets")
    return table


def _progress(done: int, total: int, what: str) -> None:
    if sys.stderr.isatty():
        bar = "#" * round(20 * done / total)
        end = "\n" if done == total else ""
        sys.stderr.write(f"\r[{bar:<20}] {done}/{total} {what}{end}")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The report's flags, on its own parser or on ``dualsim-lab report``."""
    parser.add_argument(
        "--db",
        type=Path,
        required=True,
        action="append",
        help="SQLite run store (repeat to average several runs in fitness.png)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--out", type=Path, help="write the figures and tables into this folder")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=DESCRIPTION)
    add_arguments(parser)
    args = parser.parse_args(argv)
    return run_command(PROG, lambda: report(args))


def report(args: argparse.Namespace) -> int:
    for db in args.db:
        if not db.exists():
            raise InputError(f"{db}: no such file")
    with contextlib.ExitStack() as stack:
        stores = [stack.enter_context(RunStore(db)) for db in args.db]
        data = summary(stores[0])
        if args.out is not None:
            print(write_report(stores, args.out))
            print(
                f"wrote {args.out}/: summary.json, fitness.png, restriction.png, gate.md, "
                f"candidates/*.md",
                file=sys.stderr,
            )
            return 0
    if args.json:
        print(json.dumps(data))
        return 0
    print(
        f"run {data['run']} ({data['state']}), {len(data['generations'])} generations, "
        f"{data['evaluations_stored']} evaluations stored"
    )
    print(f"{'gen':>5} {'best':>9} {'mean':>9} {'worst':>9} {'evals':>6}")
    for g in data["generations"]:
        print(
            f"{g['generation']:>5} {g['best']:9.1f} {g['mean']:9.1f} {g['worst']:9.1f} "
            f"{g['evaluations']:>6}"
        )
    if data["best"]:
        print(
            f"best: {data['best']['fitness']:.1f} at generation {data['best']['generation']}: "
            f"{data['best']['genome']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
