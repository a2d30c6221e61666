"""``dualsim-demo``: one trial of the shipped sample kick in each engine, side by side, to
see at a glance what the two engines make of the same motion (``make demo`` is the
whole pipeline in the operator console)."""

from __future__ import annotations

import argparse
import sys

from models.motion.keyframes import sample_kick
from models.task.episode import Episode
from models.task.path import disagreement, min_margin
from models.vocab import ENGINES
from sims.task.evaluator import Evaluator


def side_by_side(episodes: list[Episode]) -> str:
    fields = [
        ("fitness", lambda e: f"{e.fitness:.1f}"),
        ("upright (s)", lambda e: f"{e.upright_time:.2f}"),
        ("fell", lambda e: e.fall_cause if e.fell else "no"),
        ("ball forward (m)", lambda e: f"{e.ball_dx:+.3f}"),
        ("ball left (m)", lambda e: f"{e.ball_dy:+.3f}"),
        ("max tilt (deg)", lambda e: f"{e.max_tilt:.1f}"),
        ("min support (cm)", lambda e: f"{100 * min_margin(e.path):+.1f}"),
        ("steps", lambda e: str(e.steps)),
        ("wall time (s)", lambda e: f"{e.wall_s:.3f}"),
    ]
    lines = [f"{'':<17}" + "".join(f"{e.engine:>12}" for e in episodes)]
    lines += [f"{name:<17}" + "".join(f"{get(e):>12}" for e in episodes) for name, get in fields]
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog="dualsim-demo",
        description="Evaluate the shipped sample kick in PyBullet and in MuJoCo and compare.",
    )


def main(argv: list[str] | None = None) -> int:
    build_parser().parse_args(argv)
    motion = sample_kick()
    print(f"sample kick {motion.content_hash()[:12]}: one 5-s trial per engine", flush=True)
    episodes = []
    for engine in ENGINES:
        with Evaluator(engine) as ev:
            episodes.append(ev.evaluate(motion))
    print(side_by_side(episodes))
    com, tilt = disagreement(episodes[0].path, episodes[1].path)
    print(f"their paths apart: centre of mass {100 * com:.1f} cm, tilt {tilt:.1f} deg (RMS)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
