"""A paper-scale run on a lab cluster, projected from measured costs.

Each generation is the paper's population evaluated by ``workers`` workers that take the
next evaluation as soon as they are free (the pool keeps each one's pipeline full), then
waits for the last one: the generational barrier is the only idle time. Episode costs are
drawn from a real run's upright-time distribution times the cost of a standing episode
on one core; each evaluation also pays the scheduler's measured overhead.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from lab.bench.evaluators import EVOLVED_POPULATION, Population


@dataclass(frozen=True)
class Projection:
    workers: int
    wall_s: float
    busy: float  # the workers' mean busy share


def project(
    workers: int,
    standing_s: float,
    overhead_s: float,
    population: int = 120,
    generations: int = 500,
    seed: int = 0,
) -> Projection:
    pop = Population.load(EVOLVED_POPULATION)
    rng = np.random.default_rng(seed)
    wall = busy = 0.0
    for _ in range(generations):
        costs = standing_s * rng.choice(pop.shares, population) + overhead_s
        free = [0.0] * workers
        for c in costs:  # the next evaluation to the worker free first
            heapq.heapreplace(free, free[0] + float(c))
        span = max(free)
        wall += span
        busy += float(costs.sum()) / (workers * span)
    return Projection(workers, wall, busy / generations)
