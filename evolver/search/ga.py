"""The paper's generational GA over 416-bit genomes, driven by one explicit Generator.

One generation, from a population and its fitness: the ``elitism`` best are
copied unchanged; then, until the population is full, two parents are drawn
by tournament (``tournament_size`` individuals drawn uniformly with
replacement, the fittest wins, the first drawn on a tie), crossed over at one
uniformly chosen point (1..415) with probability ``crossover_rate`` (else
copied), and every bit of each child is flipped with probability
``mutation_rate``. The order of random draws is fixed, so a seed and a
checkpoint (population + ``Generator`` state) determine the whole run.
"""

from __future__ import annotations

import numpy as np

from models.motion.genome import N_BITS
from models.runconfig import GAConfig


def initial_population(size: int, rng: np.random.Generator) -> np.ndarray:
    return rng.integers(0, 2, (size, N_BITS), dtype=np.uint8)


def tournament(fitness: np.ndarray, size: int, rng: np.random.Generator) -> int:
    entrants = rng.integers(0, len(fitness), size)
    return int(entrants[np.argmax(fitness[entrants])])


def crossover(
    a: np.ndarray, b: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    point = int(rng.integers(1, len(a)))
    return np.concatenate([a[:point], b[point:]]), np.concatenate([b[:point], a[point:]])


def mutate(bits: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    return bits ^ (rng.random(len(bits)) < rate).astype(np.uint8)


def next_generation(
    population: np.ndarray, fitness: np.ndarray, config: GAConfig, rng: np.random.Generator
) -> np.ndarray:
    size = len(population)
    order = np.argsort(-fitness, kind="stable")
    children = [population[i].copy() for i in order[: config.elitism]]
    while len(children) < size:
        a = population[tournament(fitness, config.tournament_size, rng)]
        b = population[tournament(fitness, config.tournament_size, rng)]
        if rng.random() < config.crossover_rate:
            a, b = crossover(a, b, rng)
        children.append(mutate(a, config.mutation_rate, rng))
        if len(children) < size:
            children.append(mutate(b, config.mutation_rate, rng))
    return np.array(children, dtype=np.uint8)
