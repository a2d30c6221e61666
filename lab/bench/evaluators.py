"""``dualsim-lab bench evaluators``: evaluator speed per engine, as ratios measured side by side.

For a fixed mix of motions (StandInit held, the sample kick, seeded random
genomes), each episode is timed through the evaluator (reset, reference,
control, read-outs, fall rule, score), and right after it the same model is
stepped with the same servo law through the same ticks and the same states
(replays are exact) and nothing else: bare stepping, measured side by side
under the same machine load. Reported:
evaluations/s on one core, the evaluator/bare ratio, the projected wall time of
a paper-scale run (120 x 500 evaluations) on this machine's cores, and what the
exact reset between episodes costs against a standing episode.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.motion import genome
from models.motion.keyframes import Motion, sample_kick
from models.robot.joints import STAND_INIT
from models.task.scenario import Scenario
from models.vocab import ENGINES
from runtime.cli import renamed
from sims.engines.base import Engine
from sims.task.actuation import reference
from sims.task.evaluator import Evaluator

PAPER_EVALUATIONS = 120 * 500
#: The upright-time distribution of a real run's evaluations, kept as test data.
EVOLVED_POPULATION = Path(__file__).parents[2] / "tests" / "data" / "upright_times.json"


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


def bare_stepping(engine: Engine, motion: Motion, ticks: int) -> float:
    """Seconds to step the model with its servo through the same ticks as the episode (its
    states too: replays are exact), and nothing else: no read-outs, fall rule or score."""
    targets = reference(motion, engine.settings, Scenario())[:ticks]
    engine.reset(Scenario())
    control = engine.control
    t0 = time.perf_counter()
    for row in targets:
        control(row)
    return time.perf_counter() - t0


def bench_engine(engine: str, motions: list[Motion], repeats: int) -> EngineBench:
    """Each motion ``repeats`` times through the evaluator and through bare stepping,
    alternately; the fastest of each counts (a shared machine only ever adds time)."""
    with Evaluator(engine) as ev:
        ev.evaluate(motions[0])  # warm up caches
        eval_s = bare_s = 0.0
        steps = fell = 0
        substeps = ev.settings.substeps
        resets, standing = [], []
        for m in motions:
            best_eval = best_bare = math.inf
            for _ in range(repeats):
                t0 = time.perf_counter()
                ep = ev.evaluate(m)
                best_eval = min(best_eval, time.perf_counter() - t0)
                best_bare = min(best_bare, bare_stepping(ev.engine, m, ep.steps // substeps))
                t0 = time.perf_counter()
                ev.engine.reset(Scenario())  # what each episode pays to start exactly anew
                resets.append(time.perf_counter() - t0)
            eval_s += best_eval
            bare_s += best_bare
            steps += ep.steps
            fell += ep.fell
            if m is motions[0]:
                standing.append(best_eval)
    return EngineBench(engine, len(motions), eval_s, bare_s, steps, fell, min(resets), standing[0])


@dataclass(frozen=True)
class Population:
    """What a real run's evaluations cost: the share of a full episode they run (episodes
    end at a fall) and the share the cache spares."""

    label: str
    episode_share: float
    cached_share: float
    #: Each simulated evaluation's share of a full episode (for drawing from).
    shares: np.ndarray

    @classmethod
    def load(cls, path: Path) -> Population:
        data = json.loads(path.read_text())
        edges = np.array(data["upright_s_histogram"]["bin_edges_s"])
        counts = np.array(data["upright_s_histogram"]["counts"])
        middles = np.minimum((edges[:-1] + edges[1:]) / 2, data["episode_s"])
        middles[-1] = data["episode_s"]  # the last bin holds the robots that stood
        shares = np.repeat(middles / data["episode_s"], counts)
        cached = data["cached"] / (data["cached"] + data["simulated"])
        label = "an evolved population (stored run, generations 20+)"
        return cls(label, float(shares.mean()), cached, shares)


STANDING = Population("a population that always stands", 1.0, 0.0, np.ones(1))


def paper_scale_h(b: EngineBench, pop: Population, cores: int) -> float:
    """120 x 500 evaluations at the standing episode's cost times the population's share."""
    per = b.standing_s * pop.episode_share * (1.0 - pop.cached_share)
    return PAPER_EVALUATIONS * per / cores / 3600


def report(b: EngineBench, cores: int, populations: list[Population]) -> str:
    project_h = PAPER_EVALUATIONS * b.per_episode_s / cores / 3600
    lines = [
        f"{b.engine:<7} {b.episodes:>4} episodes ({b.fell} fell), "
        f"{b.episodes / b.evaluator_s:6.2f} eval/s on one core, "
        f"{b.per_episode_s * 1000:6.1f} ms/episode, "
        f"evaluator/bare stepping = {b.evaluator_s / b.bare_s:.3f} (overhead {b.overhead:+.1%}), "
        f"paper-scale run (120x500) of this mix on {cores} cores: {project_h:.2f} h",
        f"{'':<8}exact reset {1000 * b.reset_s:.2f} ms = {b.reset_s / b.standing_s:.2%} of a "
        f"standing episode ({1000 * b.standing_s:.0f} ms)",
    ]
    for pop in populations:
        lines.append(
            f"{'':<8}paper-scale run of {pop.label} ({pop.episode_share:.0%} of an episode, "
            f"{pop.cached_share:.0%} cached): {paper_scale_h(b, pop, cores):.2f} h on {cores} cores"
        )
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-lab bench evaluators", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--random", type=int, default=20, metavar="N", help="random genomes in the mix (default 20)"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        metavar="N",
        help="runs of each motion, the fastest counts (3)",
    )
    parser.add_argument(
        "--cores", type=int, default=os.cpu_count() or 1, help="cores to project for"
    )
    parser.add_argument(
        "--upright-times",
        type=Path,
        default=EVOLVED_POPULATION,
        metavar="FILE",
        help="upright times of a stored run's evaluations (default: the project's test data)",
    )
    renamed(parser, "--population", "--upright-times FILE", "--population N is a population's size")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    populations = [STANDING]
    if args.upright_times.exists():
        populations.insert(0, Population.load(args.upright_times))
    motions = motion_mix(args.random)
    print(
        f"mix: StandInit held, sample kick, {args.random} random genomes (seed 0); "
        f"fastest of {args.repeats} runs each"
    )
    for engine in ENGINES:
        b = bench_engine(engine, motions, args.repeats)
        print(report(b, args.cores, populations), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
