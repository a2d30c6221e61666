"""MAP-Elites (Mouret and Clune, 2015) over the repertoire's grid, for ``[run] search =
"map-elites"``: a pyribs grid archive and an emitter of pyribs' kind that breeds its elites
with the paper's own operators (single-point crossover per pair, bit flips). The two
searches differ only in who the parents are: the GA's tournament over the last
generation, or elites drawn uniformly from every cell the archive holds.

The emitter is asked and the archive told directly, not through a pyribs scheduler: a
scheduler must be told every genome it asked for, and a genome whose robot fell before
its path's first sample (early, at a slow playback) has no place in the grid.

A generation is one batch the emitter asks for (``population`` genomes); the first is
the run's generation 0 (random, and the seeds). Each genome is told to the archive at its
descriptor in the nominal world (:mod:`models.repertoire.descriptors`) with its fitness
as the run scores it, so the archive is the repertoire the store holds.

Nothing of pyribs is pickled: the archive and every draw are a function of the run's seed
and its stored generations. A resumed run replays them (no simulation), checks each batch
against its checkpoint, and goes on exactly as the uninterrupted run does.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from ribs.archives import GridArchive
from ribs.emitters import EmitterBase

from evolver.search.ga import crossover, mutate
from models.errors import InputError
from models.motion.genome import N_BITS
from models.repertoire.descriptors import grid
from models.runconfig import GAConfig, RunConfig

#: A population's descriptors, one row per genome (the run's store answers it).
Describe = Callable[[np.ndarray], np.ndarray]


def grid_archive(solution_dim: int, seed: int = 0) -> GridArchive:
    """The repertoire's grid as a pyribs archive; ``seed`` draws the elites it samples.
    (pyribs takes seconds to import: import this module only where a repertoire is made.)"""
    dims, ranges = grid()
    return GridArchive(solution_dim=solution_dim, dims=dims, ranges=ranges, seed=seed)


class BitEmitter(EmitterBase):
    """Asks for ``len(initial)`` genomes: ``initial`` first, then children of elites drawn
    uniformly with replacement (of ``initial`` while the archive is still empty), two per
    pair, crossed with probability ``crossover_rate`` and each bit flipped with
    ``mutation_rate``."""

    def __init__(self, archive: GridArchive, initial: np.ndarray, ga: GAConfig, seed: int) -> None:
        super().__init__(
            archive, solution_dim=N_BITS, bounds=None, lower_bounds=None, upper_bounds=None
        )
        self._initial = np.asarray(initial, dtype=np.uint8)
        self._ga = ga
        self._rng = np.random.default_rng(seed)
        self._asked = 0

    def ask(self) -> np.ndarray:
        self._asked += 1
        if self._asked == 1:
            return self._initial.astype(float)
        size = len(self._initial)
        pairs = (size + 1) // 2
        if self.archive.empty:
            parents = self._initial[self._rng.integers(0, size, 2 * pairs)]
        else:
            parents = self.archive.sample_elites(2 * pairs)["solution"].astype(np.uint8)
        children: list[np.ndarray] = []
        for a, b in zip(parents[0::2], parents[1::2], strict=True):
            if self._rng.random() < self._ga.crossover_rate:
                a, b = crossover(a, b, self._rng)
            children += [mutate(a, self._ga.mutation_rate, self._rng)]
            children += [mutate(b, self._ga.mutation_rate, self._rng)]
        return np.array(children[:size], dtype=float)


class MapElites:
    """The emitter asked for a batch, the archive told its scores, in turn."""

    def __init__(self, config: RunConfig, initial: np.ndarray) -> None:
        archive_seed, emitter_seed = np.random.SeedSequence([config.seed, 1]).generate_state(2)
        self.archive = grid_archive(N_BITS, int(archive_seed))
        self._emitter = BitEmitter(self.archive, initial, config.ga, int(emitter_seed))

    def ask(self) -> np.ndarray:
        return self._emitter.ask().astype(np.uint8)

    def tell(self, population: np.ndarray, fitness: np.ndarray, descriptors: np.ndarray) -> None:
        """Each genome with a place (a descriptor row without NaN) offered to the archive."""
        placed = ~np.isnan(descriptors).any(axis=1)
        if placed.any():
            self.archive.add(
                np.asarray(population, dtype=float)[placed],
                np.asarray(fitness, dtype=float)[placed],
                np.asarray(descriptors, dtype=float)[placed],
            )

    def breed(
        self, population: np.ndarray, fitness: np.ndarray, descriptors: np.ndarray
    ) -> np.ndarray:
        """The batch after ``population``, just scored."""
        self.tell(population, fitness, descriptors)
        return self.ask()

    @classmethod
    def resumed(
        cls,
        config: RunConfig,
        scored: Sequence[tuple[np.ndarray, np.ndarray]],
        describe: Describe,
        current: np.ndarray,
    ) -> MapElites:
        """The search standing where a run stopped: every scored generation (population and
        fitness, from generation 0) replayed, and ``current``, the batch being evaluated,
        asked. Refused if a replayed batch is not the stored one (another dualsim, another
        pyribs, or a store that was not written by this search)."""
        search = cls(config, scored[0][0] if scored else current)
        for g, (population, fitness) in enumerate(scored):
            search._expect(g, population)
            search.tell(population, fitness, describe(population))
        search._expect(len(scored), current)
        return search

    def _expect(self, generation: int, population: np.ndarray) -> None:
        if not np.array_equal(self.ask(), population):
            raise InputError(
                f"generation {generation} in the store is not the batch MAP-Elites asks for "
                "there, so this run cannot go on exactly as it began: resume it with the "
                "dualsim (and pyribs) that began it, or start a new run"
            )
