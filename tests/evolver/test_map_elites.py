"""evolver.search.map_elites: the pyribs scheduler that breeds the archive's elites, and
the replay a resumed run stands on. No simulation: descriptors are given."""

from __future__ import annotations

import numpy as np
import pytest

from evolver.search.map_elites import MapElites
from models.errors import InputError
from models.motion.genome import N_BITS
from models.runconfig import GAConfig, RunConfig


def config(seed: int = 0, crossover: float = 0.2, mutation: float = 0.01) -> RunConfig:
    ga = GAConfig(crossover_rate=crossover, mutation_rate=mutation)
    return RunConfig(population=8, seed=seed, search="map-elites", ga=ga)


def initial(seed: int = 5, size: int = 8) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 2, (size, N_BITS), dtype=np.uint8)


#: Eight places, one per cell: direction across the grid, lean and margin in range.
PLACES = np.array([[-40.0 + 10 * i, 5.0 * i, -0.07 + 0.01 * (i % 5)] for i in range(8)])


def rows(population: np.ndarray) -> set[bytes]:
    return {r.tobytes() for r in population.astype(np.uint8)}


def test_the_first_batch_is_the_runs_generation_0():
    first = initial()
    assert np.array_equal(MapElites(config(), first).ask(), first)


def test_without_operators_every_child_is_an_elite_of_the_archive():
    search = MapElites(config(crossover=0.0, mutation=0.0), initial())
    first = search.ask()
    # two of the eight in one cell: the fitter one is the elite, the other is gone
    places = PLACES.copy()
    places[1] = places[0]
    fitness = np.arange(8, dtype=float)
    child = search.breed(first, fitness, places)
    elites = rows(first) - {first[0].tobytes()}
    assert rows(child) <= elites
    assert len(rows(child)) > 1  # drawn from several cells, not one


def test_crossover_splices_two_elites_at_one_point():
    search = MapElites(config(crossover=1.0, mutation=0.0), initial())
    first = search.ask()
    children = search.breed(first, np.ones(8), PLACES)
    for child in children:
        spliced = any(
            np.array_equal(child[:cut], a[:cut]) and np.array_equal(child[cut:], b[cut:])
            for a in first
            for b in first
            for cut in range(1, N_BITS)
        )
        assert spliced


def test_the_same_seed_asks_the_same_and_another_seed_otherwise():
    def second(seed: int) -> np.ndarray:
        search = MapElites(config(seed=seed), initial())
        return search.breed(search.ask(), np.arange(8.0), PLACES)

    assert np.array_equal(second(1), second(1))
    assert not np.array_equal(second(1), second(2))


def describe(population: np.ndarray) -> np.ndarray:
    """A place that is a function of the genome, as a play in the nominal world is."""
    return PLACES[population[:, :64].sum(axis=1) % len(PLACES)]


def score(population: np.ndarray) -> np.ndarray:
    return population[:, 64:128].sum(axis=1).astype(float)


def test_a_resumed_search_asks_what_the_uninterrupted_one_does():
    whole = MapElites(config(), initial())
    scored = []
    population = whole.ask()
    for _ in range(4):
        scored.append((population, score(population)))
        population = whole.breed(population, score(population), describe(population))
    resumed = MapElites.resumed(config(), scored, describe, population)
    assert np.array_equal(
        resumed.breed(population, score(population), describe(population)),
        whole.breed(population, score(population), describe(population)),
    )


def test_a_genome_without_a_place_stays_out_of_the_archive():
    search = MapElites(config(), initial())
    first = search.ask()
    places = PLACES.copy()
    places[3] = np.nan  # its robot fell before the path's first sample
    search.tell(first, np.full(8, 100.0), places)
    kept = rows(search.archive.data("solution"))
    assert len(kept) == 7 and first[3].tobytes() not in kept


def test_with_no_place_yet_it_breeds_from_the_first_batch():
    search = MapElites(config(crossover=0.0, mutation=0.0), initial())
    first = search.ask()
    second = search.breed(first, np.ones(8), np.full((8, 3), np.nan))
    assert len(search.archive) == 0
    assert rows(second) <= rows(first) and not np.array_equal(second, first)


def test_a_store_the_search_did_not_write_is_refused_on_resume():
    first = initial()
    other = initial(seed=6)
    with pytest.raises(InputError, match="generation 1 in the store is not the batch"):
        MapElites.resumed(config(), [(first, np.ones(8))], lambda pop: PLACES, other)
