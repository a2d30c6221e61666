"""``dualsim-lab bench settings``: choose each engine's physics settings from measurements.

For each engine, every candidate setting (time step, solver iterations, and MuJoCo's
integrator, solver and friction cone) plays the agreement battery's motions — the
reference motions and the 20 evolved ones, at speeds 0.25, 0.5 and 1 — and a standing
robot for T. Each is compared with the same engine at a reference setting (a fine time
step, many iterations), measured in the same run: its cost per standing episode, and
whether it keeps the reference's physics (fall decisions, torso tilt, ball travel).
The fastest setting within the tolerances below is the one to run with; the run file
still fixes and records whichever a run uses.

Tolerances (against the engine's own reference): fall decisions agree on at least 95 %
of the battery; median torso-tilt RMS difference at most 2 degrees; median difference of
the ball's travel at most 0.1 m.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from lab.bench.agreement import SPEEDS, evolved_motions, reference_motions
from models.errors import InputError
from models.motion.keyframes import Motion
from models.motion.speed import SETTLE_S, Playback
from models.robot.joints import STAND_INIT
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.task.settings import SimSettings, default_settings
from models.vocab import Engine
from runtime.cli import renamed
from sims.task.evaluator import make_engine
from sims.task.kick import Trace, run_episode

MIN_FALL_AGREEMENT = 0.95
MAX_TILT_RMS_DEG = 2.0
MAX_BALL_DIFF_M = 0.1
#: Each engine's reference: its default settings with a fine step and many iterations
#: (the same contact and friction model: those belong to the robot, not to numerics).
REFERENCE = {"timestep": 0.001, "solver_iterations": 100, "integrator": "implicitfast"}
#: Candidates, as changes to the engine's default settings.
CANDIDATES: dict[str, list[dict[str, Any]]] = {
    Engine.BULLET: [
        {"timestep": 0.0025, "solver_iterations": 20},
        {"timestep": 0.005, "solver_iterations": 20},
        {"timestep": 0.005, "solver_iterations": 10},
        {"timestep": 0.005, "solver_iterations": 5},
        {"timestep": 0.01, "solver_iterations": 10},
    ],
    Engine.MUJOCO: [
        {"timestep": 0.002, "solver_iterations": 20, "integrator": "implicitfast"},
        {"timestep": 0.005, "solver_iterations": 20, "integrator": "implicitfast"},
        {"timestep": 0.005, "solver_iterations": 20, "integrator": "euler"},
        {"timestep": 0.005, "solver_iterations": 10, "integrator": "euler"},
        {"timestep": 0.005, "solver_iterations": 20, "integrator": "euler", "solver": "cg"},
        {"timestep": 0.005, "solver_iterations": 20, "integrator": "euler",
         "friction_cone": "pyramidal"},
        {"timestep": 0.01, "solver_iterations": 20, "integrator": "euler"},
    ],
}  # fmt: skip


@dataclass(frozen=True)
class Played:
    episode: Episode
    tilt: np.ndarray


@dataclass(frozen=True)
class Measured:
    changes: dict[str, Any]
    standing_s: float
    played: list[Played]


@dataclass(frozen=True)
class Verdict:
    changes: dict[str, Any]
    standing_s: float
    speedup: float
    falls_agree: float
    tilt_rms_deg: float
    ball_diff_m: float
    #: Why the engine refused the setting ("" if it ran).
    refused: str = ""

    @property
    def passes(self) -> bool:
        return (
            not self.refused
            and self.falls_agree >= MIN_FALL_AGREEMENT
            and self.tilt_rms_deg <= MAX_TILT_RMS_DEG
            and self.ball_diff_m <= MAX_BALL_DIFF_M
        )


def measure(
    engine_name: str, changes: dict[str, Any], motions: list[Motion], repeats: int
) -> Measured:
    settings: SimSettings = default_settings(engine_name).with_(**changes)
    engine = make_engine(engine_name, settings)
    try:
        stand = Motion(np.tile(STAND_INIT, (4, 1)), np.ones(4))
        run_episode(engine, stand, Scenario())  # warm up
        t0 = time.perf_counter()
        for _ in range(repeats):
            run_episode(engine, stand, Scenario())
        standing = (time.perf_counter() - t0) / repeats
        played = []
        for m in motions:
            for speed in SPEEDS:
                trace = Trace()
                ep = run_episode(engine, m, Scenario(), Playback(5.0, speed, SETTLE_S), trace=trace)
                played.append(Played(ep, np.array(trace.tilt)))
    finally:
        engine.close()
    return Measured(changes, standing, played)


def judge(m: Measured, ref: Measured) -> Verdict:
    pairs = list(zip(m.played, ref.played, strict=True))
    agree = np.mean([a.episode.fell == b.episode.fell for a, b in pairs])
    tilts = []
    for a, b in pairs:
        n = min(len(a.tilt), len(b.tilt))
        if n:
            tilts.append(math.sqrt(float(np.mean((a.tilt[:n] - b.tilt[:n]) ** 2))))
    balls = [abs(a.episode.ball_dx - b.episode.ball_dx) for a, b in pairs]
    return Verdict(
        m.changes,
        m.standing_s,
        ref.standing_s / m.standing_s,
        float(agree),
        float(np.median(tilts)),
        float(np.median(balls)),
    )


def sweep(engine_name: str, repeats: int) -> list[Verdict]:
    motions = list((reference_motions() | evolved_motions()).values())
    ref = measure(engine_name, REFERENCE, motions, repeats)
    verdicts = [judge(ref, ref)]
    for changes in CANDIDATES[engine_name]:
        try:
            verdicts.append(judge(measure(engine_name, changes, motions, repeats), ref))
        except InputError as exc:
            verdicts.append(Verdict(changes, math.nan, math.nan, 0.0, math.nan, math.nan, str(exc)))
        print(f"  {engine_name} {describe(changes)} measured", file=sys.stderr, flush=True)
    return verdicts


def describe(changes: dict[str, Any]) -> str:
    parts = [f"{1000 * changes['timestep']:g} ms", f"{changes['solver_iterations']} it"]
    parts += [f"{v}" for k, v in changes.items() if k not in ("timestep", "solver_iterations")]
    return ", ".join(parts)


def table(engine_name: str, verdicts: list[Verdict]) -> str:
    lines = [
        f"{engine_name}: {'setting':<40} {'standing':>9} {'speedup':>8} {'falls':>6}"
        f" {'tilt':>6} {'ball':>7}",
    ]
    for v in verdicts:
        mark = "ok" if v.passes else "--"
        if v.refused:
            lines.append(f"  {mark} {describe(v.changes):<40} refused: {v.refused}")
            continue
        lines.append(
            f"  {mark} {describe(v.changes):<40} {1000 * v.standing_s:>6.1f} ms {v.speedup:>7.2f}x"
            f" {100 * v.falls_agree:>5.1f}% {v.tilt_rms_deg:>5.2f}° {v.ball_diff_m:>5.3f} m"
        )
    best = min((v for v in verdicts[1:] if v.passes), key=lambda v: v.standing_s, default=None)
    lines.append(f"  fastest within tolerances: {describe(best.changes) if best else 'none'}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-lab bench settings",
        description=__doc__,
    )
    parser.add_argument(
        "--engine",
        action="append",
        choices=list(Engine),
        help="an engine to sweep (repeatable; default both)",
    )
    renamed(parser, "--engines", "--engine, repeated (--engine bullet --engine mujoco)")
    parser.add_argument(
        "--repeats", type=int, default=5, metavar="N", help="standing episodes timed (5)"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    for name in dict.fromkeys(args.engine or list(Engine)):
        print(table(name, sweep(name, args.repeats)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
