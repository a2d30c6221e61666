"""``dualsim-eval``: one kick trial of a motion or genome in one engine."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from models.motion import genome
from models.motion.keyframes import Motion
from models.task.episode import Episode
from models.task.path import min_margin
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.vocab import ENGINES, Engine
from runtime.cli import run_command
from sims.task.evaluator import Evaluator

PROG = "dualsim-eval"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Play a motion for one 5-s kick trial in PyBullet or MuJoCo and print the episode: "
            "the paper's fitness (100 t, or (1 + d) 100 t when the ball went forward), the "
            "time upright, the fall and its cause, the ball's travel, the peak torso tilt."
        ),
    )
    parser.add_argument(
        "--engine", choices=ENGINES, default=Engine.BULLET, help="physics engine (default: bullet)"
    )
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--motion", type=Path, help="motion file (format dualsim.motion/1)")
    src.add_argument("--genome", help="416-bit genome as 104 hex digits")
    parser.add_argument(
        "--scenario", type=Path, help="perturbation file (JSON; see models/task/scenario.py)"
    )
    parser.add_argument(
        "--speed", type=float, default=1.0, help="play slower: 0.5 = half speed (default 1)"
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object instead of a table"
    )
    return parser


def format_episode(ep: Episode) -> str:
    rows = [
        ("engine", ep.engine),
        ("fitness", f"{ep.fitness:.1f}"),
        ("upright", f"{ep.upright_time:.2f} s"),
        ("fell", f"yes ({ep.fall_cause})" if ep.fell else "no"),
        ("ball forward", f"{ep.ball_dx:+.3f} m"),
        ("ball left", f"{ep.ball_dy:+.3f} m"),
        ("max tilt", f"{ep.max_tilt:.1f} deg"),
        ("min support", _margin(ep)),
        ("steps", str(ep.steps)),
        ("wall time", f"{ep.wall_s:.3f} s"),
    ]
    return "\n".join(f"{k:<13} {v}" for k, v in rows)


def _margin(ep: Episode) -> str:
    """The path's closest approach to tipping, in words (:mod:`models.task.path`)."""
    m = min_margin(ep.path)
    if math.isnan(m):
        return "-"
    if m > 0:
        return f"{100 * m:+.1f} cm (the centre of mass inside the feet's support throughout)"
    return f"{100 * m:+.1f} cm (at its closest, leaning out of the support or on a foot's edge)"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return run_command(PROG, lambda: evaluate(args))


def evaluate(args: argparse.Namespace) -> int:
    motion = (
        Motion.load(args.motion) if args.motion else genome.decode(genome.from_hex(args.genome))
    )
    scenario = Scenario.load(args.scenario) if args.scenario else Scenario()
    with Evaluator(args.engine, default_settings(args.engine)) as ev:
        episode = ev.evaluate(motion, scenario, args.speed)
    if args.json:
        print(json.dumps(episode.to_dict()))
    else:
        print(format_episode(episode))
    return 0


if __name__ == "__main__":
    sys.exit(main())
