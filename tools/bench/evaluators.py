"""``dualsim-bench``: evaluator speed per engine, as ratios measured side by side.

For a fixed mix of motions (StandInit held, the sample kick, seeded random
genomes), each episode is timed through the evaluator (reset, reference,
control, read-outs, fall rule, score), and within the same episode the time
spent inside the engine's own step calls is timed too: that is bare stepping
of the same model with the same servo law for the same steps through the same
states, measured side by side under the same machine load. Reported:
evaluations/s on one core, the evaluator/bare ratio, the projected wall time of
a paper-scale run (120 x 500 evaluations) on this machine's cores, and what the
exact reset between episodes costs against a standing episode.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from models.motion import genome
from models.motion.keyframes import Motion, sample_kick
from models.robot.joints import STAND_INIT
from models.task.scenario import Scenario
from models.vocab import ENGINES
from sims.task.evaluator import Evaluator

PAPER_EVALUATIONS = 120 * 500


def motion_mix(n_random: int, seed: int = 0) -> list[Motion]:
    rng = np.random.default_rng(seed)
    held = Motion(np.tile(STAND_INIT, (4, 1)), np.ones(4))
    randoms = [genome.decode(rng.integers(0, 2, genome.N_BITS)) for _ in range(n_random)]
    return [held, sample_kick(), *randoms]


@dataclass(frozen=True)
class EngineBench:
    engine: str
    episodes: int
    evaluator_s: float
    bare_s: float
    steps: int
    fell: int
    #: One exact reset after an episode, and one episode of StandInit held for T (s).
    reset_s: float
    standing_s: float

    @property
    def overhead(self) -> float:
        return self.evaluator_s / self.bare_s - 1.0

    @property
    def per_episode_s(self) -> float:
        return self.evaluator_s / self.episodes


def bench_engine(engine: str, motions: list[Motion], repeats: int) -> EngineBench:
    with Evaluator(engine) as ev:
        ev.evaluate(motions[0])  # warm up caches
        eval_s = bare_s = reset_s = standing_s = 0.0
        steps = fell = 0
        for _ in range(repeats):
            for m in motions:
                t0 = time.perf_counter()
                ep = ev.evaluate(m)
                eval_s += time.perf_counter() - t0
                bare_s += ev.engine.physics_s
                steps += ep.steps
                fell += ep.fell
                t0 = time.perf_counter()
                ev.engine.reset(Scenario())  # what each episode pays to start exactly anew
                reset_s += time.perf_counter() - t0
            t0 = time.perf_counter()
            ev.evaluate(motions[0])
            standing_s += time.perf_counter() - t0
    n = repeats * len(motions)
    return EngineBench(engine, n, eval_s, bare_s, steps, fell, reset_s / n, standing_s / repeats)


def report(b: EngineBench, cores: int) -> str:
    project_h = PAPER_EVALUATIONS * b.per_episode_s / cores / 3600
    return (
        f"{b.engine:<7} {b.episodes:>4} episodes ({b.fell} fell), "
        f"{b.episodes / b.evaluator_s:6.2f} eval/s on one core, "
        f"{b.per_episode_s * 1000:6.1f} ms/episode, "
        f"evaluator/bare stepping = {b.evaluator_s / b.bare_s:.3f} (overhead {b.overhead:+.1%}), "
        f"paper-scale run (120x500) on {cores} cores: {project_h:.2f} h\n"
        f"{'':<8}exact reset {1000 * b.reset_s:.2f} ms = {b.reset_s / b.standing_s:.2%} of a "
        f"standing episode ({1000 * b.standing_s:.0f} ms)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dualsim-bench", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--random", type=int, default=20, help="random genomes in the mix (default 20)"
    )
    parser.add_argument("--repeats", type=int, default=2, help="passes over the mix (default 2)")
    parser.add_argument(
        "--cores", type=int, default=os.cpu_count() or 1, help="cores to project for"
    )
    args = parser.parse_args(argv)
    motions = motion_mix(args.random)
    print(
        f"mix: StandInit held, sample kick, {args.random} random genomes (seed 0); x{args.repeats}"
    )
    for engine in ENGINES:
        print(report(bench_engine(engine, motions, args.repeats), args.cores), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
