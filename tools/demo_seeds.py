"""``python -m tools.demo_seeds --db DB``: make the demo's seed file again.

Runs the demo's own run (``tui.demo.DemoSettings``, without seeds: PyBullet evolves,
MuJoCo validates) to its last generation in ``DB`` (skipped if ``DB`` holds it already),
then writes every candidate the gate validated there at a speed the demo offers to
``models/data/seeds/demo.json``, with the command and the commit that made them.

The demo's gate judges them in the file's order, so the file puts first the kick with
the most margin: the lowest peak torso tilt over its trials at the speeds it was
validated at (a rule chosen before the demo judges them; the demo's trials are new
worlds, drawn for its own candidate ids).
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

from evolver.gate.tables import GateStore
from evolver.store import RunStore
from models.errors import InputError
from models.motion.seeds import Seeds
from models.vocab import CandidateState, Verdict
from runtime.cli import run_command
from runtime.zenoh_cli import free_endpoint
from tui.demo import DemoSettings

PROG = "python -m tools.demo_seeds"
OUT = Path(__file__).parents[1] / "models" / "data" / "seeds" / "demo.json"


def _commit() -> str:
    done = subprocess.run(
        ["git", "-C", str(OUT.parent), "describe", "--always", "--dirty"],
        capture_output=True,
        text=True,
    )
    return done.stdout.strip() or "unknown"


def _evolve(db: Path) -> None:
    run_file = db.with_suffix(".toml")
    run_file.write_text(replace(DemoSettings(), seeds=()).run_file())
    cmd = [sys.executable, "-m", "evolver.cli", "run", "--db", str(db)]
    cmd += ["--run-file", str(run_file), "-l", free_endpoint()]
    if subprocess.run(cmd).returncode != 0:
        raise InputError(f"the demo's run in {db} did not finish")


def _validated(db: Path) -> list[str]:
    """The genomes of the candidates validated at a speed the demo offers, the one with
    the most margin first."""
    offered = set(DemoSettings().speeds())
    with RunStore(db) as store:
        gate = GateStore(store)
        margin = {}
        for c in gate.all():
            passed = offered & {
                v.speed for v in gate.speeds(c.id) if v.verdict == Verdict.VALIDATED
            }
            if c.state != CandidateState.VALIDATED or not passed:
                continue
            margin[c.genome] = max(
                t.episode.max_tilt for t in gate.trials(c.id) if t.speed in passed
            )
    return sorted(margin, key=margin.__getitem__)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[1])
    parser.add_argument("--db", type=Path, required=True, help="the demo run's SQLite store")
    parser.add_argument("--out", type=Path, default=OUT, help=f"seed file (default {OUT})")
    args = parser.parse_args(argv)

    def body() -> int:
        if not args.db.exists():
            _evolve(args.db)
        genomes = _validated(args.db)
        if not genomes:
            raise InputError(f"{args.db}: the gate validated no candidate")
        made_by = (
            f"{PROG} --db {args.db.name} (the demo's run file without seeds; commit "
            f"{_commit()}, {datetime.date.today().isoformat()}): the candidates it validated "
            "at a speed the demo offers, the least peak torso tilt in their trials first"
        )
        args.out.write_text(Seeds(tuple(genomes), made_by).to_json(), "utf-8")
        print(f"{len(genomes)} genomes -> {args.out}", file=sys.stderr)
        return 0

    return run_command(PROG, body)


if __name__ == "__main__":
    raise SystemExit(main())
