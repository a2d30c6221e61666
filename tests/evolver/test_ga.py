"""evolver.search.ga: tournament selection, one-point crossover, bit-flip mutation, one generation.

Expected values come from the module docstring's operator definitions, written out
independently here. Statistical tests use fixed seeds; their bounds are 6+ standard
deviations wide (so a change of seed cannot make them flake) yet catch a wrong operator
(a doubled mutation rate, a tournament that ignores fitness, a cut point at 0 or 416).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evolver.search.ga import crossover, initial_population, mutate, next_generation, tournament
from models.runconfig import GAConfig

N_BITS = 416
FAST = settings(max_examples=30, deadline=None, database=None)


def bits(seed: int, n: int = N_BITS) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 2, n, dtype=np.uint8)


def within(count: float, n: int, p: float, sds: float = 6.0) -> bool:
    """``count`` successes of ``n`` trials is within ``sds`` standard deviations of n p."""
    return abs(count - n * p) <= sds * math.sqrt(n * p * (1 - p))


def row_set(pop: np.ndarray) -> set[bytes]:
    return {row.tobytes() for row in np.asarray(pop, dtype=np.uint8)}


# --- initial population --------------------------------------------------------------------


def test_initial_population_is_random_bits_of_the_genome_length():
    pop = initial_population(50, np.random.default_rng(0))
    assert pop.shape == (50, N_BITS)
    assert set(np.unique(pop)) <= {0, 1}
    # Fair coins: 20 800 bits, mean 0.5 (sd of the count 72).
    assert within(int(pop.sum()), pop.size, 0.5)
    assert len(row_set(pop)) == 50


# --- tournament ------------------------------------------------------------------------------


def test_tournament_of_size_one_is_uniform_whatever_the_fitness():
    n, draws = 10, 20_000
    fitness = np.arange(n, dtype=float) ** 2  # distinct, so a fitness-biased pick shows
    rng = np.random.default_rng(1)
    counts = np.bincount([tournament(fitness, 1, rng) for _ in range(draws)], minlength=n)
    assert counts.sum() == draws
    for c in counts:
        assert within(c, draws, 1 / n), counts


def test_tournament_of_size_k_picks_the_i_th_best_with_the_order_statistic_probability():
    """Drawing k with replacement, the winner is the i-th best (1 = best) with probability
    ((N - i + 1)/N)^k - ((N - i)/N)^k; for the best that is 1 - (1 - 1/N)^k."""
    n, k, draws = 10, 3, 20_000
    rng_f = np.random.default_rng(2)
    fitness = rng_f.permutation(n).astype(float) * 7.5 - 20.0  # distinct, shuffled, some < 0
    rank_of = {int(idx): r for r, idx in enumerate(np.argsort(-fitness), start=1)}
    rng = np.random.default_rng(3)
    wins = np.zeros(n + 1, dtype=int)
    for _ in range(draws):
        wins[rank_of[tournament(fitness, k, rng)]] += 1
    p_best = 1 - (1 - 1 / n) ** k
    assert p_best == pytest.approx(0.271)
    assert within(wins[1], draws, p_best)
    # A uniform pick would give 0.1 for the best: far outside the bound above.
    assert not within(draws / n, draws, p_best)
    for i in range(1, n + 1):
        p = ((n - i + 1) / n) ** k - ((n - i) / n) ** k
        assert within(wins[i], draws, p), (i, wins)


def test_tournament_winner_is_an_entrant_with_the_highest_fitness_first_drawn_on_a_tie():
    """The entrants are ``size`` uniform draws with replacement (rng.integers(0, N, size));
    the fittest wins and, on a tie, the one drawn first."""
    n, k = 8, 4
    for seed in range(300):
        fit_rng = np.random.default_rng(10_000 + seed)
        fitness = fit_rng.integers(0, 3, n).astype(float)  # many ties
        entrants = np.random.default_rng(seed).integers(0, n, k)
        expected = int(entrants[0])
        for e in entrants[1:]:
            if fitness[e] > fitness[expected]:  # strictly better: a tie keeps the earlier one
                expected = int(e)
        assert tournament(fitness, k, np.random.default_rng(seed)) == expected


def test_tournament_with_all_fitness_equal_returns_the_first_drawn():
    n, k = 20, 5
    fitness = np.full(n, 3.0)
    for seed in range(50):
        first = int(np.random.default_rng(seed).integers(0, n, k)[0])
        assert tournament(fitness, k, np.random.default_rng(seed)) == first


def test_tournament_as_large_as_the_population_almost_always_finds_the_best():
    n = 10
    fitness = np.linspace(0.0, 1.0, n)[::-1].copy()  # index 0 is best
    rng = np.random.default_rng(4)
    draws = 2000
    best = sum(tournament(fitness, n, rng) == 0 for _ in range(draws))
    assert within(best, draws, 1 - 0.9**n)


# --- crossover -------------------------------------------------------------------------------


def cut_of(child1: np.ndarray, child2: np.ndarray) -> int:
    """The cut point of crossover(zeros, ones): child1 must be 0^p 1^(416-p), child2 its
    complement."""
    p = int(np.count_nonzero(child1 == 0))
    expected1 = np.concatenate([np.zeros(p, np.uint8), np.ones(N_BITS - p, np.uint8)])
    assert np.array_equal(child1, expected1)
    assert np.array_equal(child2, 1 - expected1)
    return p


def test_crossover_children_are_complementary_one_point_recombinations():
    for seed in range(40):
        a, b = bits(2 * seed), bits(2 * seed + 1)
        a0, b0 = a.copy(), b.copy()
        c1, c2 = crossover(a, b, np.random.default_rng(seed))
        assert np.array_equal(a, a0) and np.array_equal(b, b0)  # parents untouched
        assert c1.shape == c2.shape == (N_BITS,)
        # The same generator state cuts zeros/ones at the same point.
        p = cut_of(
            *crossover(
                np.zeros(N_BITS, np.uint8), np.ones(N_BITS, np.uint8), np.random.default_rng(seed)
            )
        )
        assert 1 <= p <= N_BITS - 1
        assert np.array_equal(c1, np.concatenate([a[:p], b[p:]]))
        assert np.array_equal(c2, np.concatenate([b[:p], a[p:]]))


@FAST
@given(st.integers(0, 2**32 - 1))
def test_crossover_preserves_each_position_between_the_two_children(seed):
    a, b = bits(seed), bits(seed + 1)
    c1, c2 = crossover(a, b, np.random.default_rng(seed))
    # Position by position the pair {c1[i], c2[i]} is the pair {a[i], b[i]}.
    assert np.array_equal(np.minimum(c1, c2), np.minimum(a, b))
    assert np.array_equal(np.maximum(c1, c2), np.maximum(a, b))
    # And exactly one cut: c1 comes from a then from b.
    from_a = (c1 == a) & (a != b)
    from_b = (c1 == b) & (a != b)
    ia, ib = np.flatnonzero(from_a), np.flatnonzero(from_b)
    if len(ia) and len(ib):
        assert ia.max() < ib.min()


def test_crossover_cut_point_is_uniform_over_1_to_415():
    rng = np.random.default_rng(5)
    zeros, ones = np.zeros(N_BITS, np.uint8), np.ones(N_BITS, np.uint8)
    draws = 415 * 100
    cuts = np.array([cut_of(*crossover(zeros, ones, rng)) for _ in range(draws)])
    assert cuts.min() == 1  # reached, and never 0 (a copy)
    assert cuts.max() == 415  # reached, and never 416 (a copy)
    counts = np.bincount(cuts, minlength=N_BITS + 1)
    assert counts[0] == 0 and counts[N_BITS] == 0
    # Mean of U{1..415} is 208, sd of one draw sqrt((415^2 - 1)/12) = 119.8.
    sd_mean = math.sqrt((415**2 - 1) / 12) / math.sqrt(draws)
    assert abs(cuts.mean() - 208) < 6 * sd_mean
    # Pearson chi-square over the 415 cells: df 414, sd sqrt(828) = 28.8.
    expected = draws / 415
    chi2 = float(((counts[1:N_BITS] - expected) ** 2 / expected).sum())
    assert chi2 < 414 + 6 * math.sqrt(2 * 414)


# --- mutation --------------------------------------------------------------------------------


def test_mutation_flips_each_bit_with_the_given_probability():
    rng = np.random.default_rng(6)
    rate, trials = 0.01, 2000
    per_position = np.zeros(N_BITS, dtype=int)
    for t in range(trials):
        b = bits(t)
        per_position += mutate(b, rate, rng) != b
    total = int(per_position.sum())
    n = trials * N_BITS  # 832 000 bits: expect 8320 flips, sd 91
    assert within(total, n, rate)
    assert not within(total, n, 0.02)  # twice the rate would be far outside
    assert not within(total, n, 0.005)
    # Every position is mutable, none is flipped nearly always (mean 20 per position).
    assert per_position.max() <= 20 + 6 * math.sqrt(20)
    assert np.count_nonzero(per_position) > N_BITS * 0.9


def test_mutation_at_rate_0_5_flips_half():
    rng = np.random.default_rng(7)
    zeros = np.zeros(N_BITS, np.uint8)
    flips = sum(int(mutate(zeros, 0.5, rng).sum()) for _ in range(100))
    assert within(flips, 100 * N_BITS, 0.5)


@FAST
@given(st.integers(0, 2**32 - 1))
def test_mutation_rate_0_keeps_and_rate_1_flips_every_bit(seed):
    b = bits(seed)
    kept = mutate(b, 0.0, np.random.default_rng(seed))
    flipped = mutate(b, 1.0, np.random.default_rng(seed))
    assert np.array_equal(kept, b)
    assert np.array_equal(flipped, 1 - b)
    assert set(np.unique(flipped)) <= {0, 1}


# --- one generation --------------------------------------------------------------------------


def population(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pop = rng.integers(0, 2, (n, N_BITS), dtype=np.uint8)
    fitness = rng.permutation(n).astype(float) * 3.0 + 0.5  # distinct
    return pop, fitness


@pytest.mark.parametrize("n", [2, 7, 10, 120])
def test_next_generation_keeps_the_population_size(n):
    pop, fitness = population(n, n)
    nxt = next_generation(
        pop, fitness, GAConfig(tournament_size=min(3, n)), np.random.default_rng(0)
    )
    assert nxt.shape == (n, N_BITS)
    assert nxt.dtype == np.uint8
    assert set(np.unique(nxt)) <= {0, 1}


def test_next_generation_does_not_modify_its_input():
    pop, fitness = population(20, 1)
    pop0, fit0 = pop.copy(), fitness.copy()
    next_generation(
        pop, fitness, GAConfig(mutation_rate=0.5, crossover_rate=1.0), np.random.default_rng(0)
    )
    assert np.array_equal(pop, pop0) and np.array_equal(fitness, fit0)


def test_elitism_one_copies_the_best_unchanged_as_the_first_row():
    for seed in range(10):
        pop, fitness = population(30, seed)
        best = int(np.argmax(fitness))
        # Even with every other bit flipped, the elite row is untouched.
        cfg = GAConfig(tournament_size=3, crossover_rate=1.0, mutation_rate=1.0, elitism=1)
        nxt = next_generation(pop, fitness, cfg, np.random.default_rng(seed))
        assert np.array_equal(nxt[0], pop[best])


@pytest.mark.parametrize("elitism", [0, 1, 3, 9])
def test_elitism_copies_exactly_the_best_rows_first(elitism):
    pop, fitness = population(10, 42)
    top = np.argsort(-fitness)[:elitism]
    # mutation 1 flips every non-elite bit, so non-elite children equal no parent row
    # (complements of random rows), while the elite rows stay.
    cfg = GAConfig(tournament_size=2, crossover_rate=0.0, mutation_rate=1.0, elitism=elitism)
    nxt = next_generation(pop, fitness, cfg, np.random.default_rng(0))
    assert sorted(r.tobytes() for r in nxt[:elitism]) == sorted(pop[i].tobytes() for i in top)
    parents = row_set(pop)
    for row in nxt[elitism:]:
        assert row.tobytes() not in parents
        assert (1 - row).tobytes() in parents


def test_with_no_crossover_and_no_mutation_every_child_is_a_parent():
    pop, fitness = population(25, 3)
    parents = row_set(pop)
    cfg = GAConfig(tournament_size=3, crossover_rate=0.0, mutation_rate=0.0, elitism=2)
    nxt = next_generation(pop, fitness, cfg, np.random.default_rng(11))
    assert row_set(nxt) <= parents
    # Selection pressure: the children are not just a copy of the population.
    assert len(row_set(nxt)) < len(parents)


def test_with_no_crossover_and_no_mutation_tournament_selection_prefers_the_fit():
    """Tournament of 3 over N = 10 picks the best with p = 0.271 per child (0.1 uniform)."""
    n = 10
    pop, fitness = population(n, 5)
    best = pop[int(np.argmax(fitness))].tobytes()
    cfg = GAConfig(tournament_size=3, crossover_rate=0.0, mutation_rate=0.0, elitism=0)
    rng = np.random.default_rng(12)
    copies = 0
    gens = 500
    for _ in range(gens):
        nxt = next_generation(pop, fitness, cfg, rng)
        copies += sum(r.tobytes() == best for r in nxt)
    assert within(copies, gens * n, 1 - 0.9**3)


def test_crossover_rate_is_per_pair():
    """With tournament 1 over 100 distinct random rows and no mutation, a pair that is
    crossed over yields children equal to no parent (except in rare cases: the same parent
    twice, p = 1, p = 415), a pair that is not crossed yields two parents."""
    n, gens, rate = 100, 20, 0.2
    cfg = GAConfig(tournament_size=1, crossover_rate=rate, mutation_rate=0.0, elitism=0)
    rng = np.random.default_rng(13)
    crossed = pairs = 0
    for g in range(gens):
        pop, fitness = population(n, 100 + g)
        parents = row_set(pop)
        nxt = next_generation(pop, fitness, cfg, rng)
        for i in range(0, n, 2):
            new = [nxt[j].tobytes() not in parents for j in (i, i + 1)]
            assert new[0] == new[1]  # both children come from the same event
            crossed += new[0]
            pairs += 1
    assert pairs == 1000
    # Crossed pairs: about 1000 x 0.2 x (1 - 1/100 - ~1/415); sd 12.6.
    assert abs(crossed - pairs * rate * 0.99) <= 6 * math.sqrt(pairs * rate * (1 - rate))
    assert crossed > 0


def test_mutation_rate_is_per_bit_in_next_generation():
    n, gens = 100, 20
    pop = np.zeros((n, N_BITS), np.uint8)
    fitness = np.arange(n, dtype=float)
    cfg = GAConfig(tournament_size=3, crossover_rate=0.2, mutation_rate=0.01, elitism=1)
    rng = np.random.default_rng(14)
    flips = sum(int(next_generation(pop, fitness, cfg, rng)[1:].sum()) for _ in range(gens))
    bits_total = gens * (n - 1) * N_BITS  # 823 680 bits, expect 8237 flips, sd 90
    assert within(flips, bits_total, 0.01)
    assert not within(flips, bits_total, 0.02)


def test_same_seed_same_generation_different_seed_different():
    pop, fitness = population(40, 8)
    cfg = GAConfig()
    a = next_generation(pop, fitness, cfg, np.random.default_rng(123))
    b = next_generation(pop, fitness, cfg, np.random.default_rng(123))
    c = next_generation(pop, fitness, cfg, np.random.default_rng(124))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_restored_generator_state_continues_the_run_identically():
    pop, fitness = population(30, 9)
    cfg = GAConfig()
    rng = np.random.default_rng(77)
    first = next_generation(pop, fitness, cfg, rng)
    state = rng.bit_generator.state
    second = next_generation(first, fitness, cfg, rng)
    resumed = np.random.default_rng()
    resumed.bit_generator.state = state
    assert np.array_equal(next_generation(first, fitness, cfg, resumed), second)


def test_onemax_best_never_decreases_with_elitism_and_improves():
    rng = np.random.default_rng(2024)
    cfg = GAConfig(tournament_size=3, crossover_rate=0.2, mutation_rate=0.01, elitism=1)
    pop = initial_population(30, rng)
    bests, means = [], []
    for _ in range(41):
        fitness = pop.sum(axis=1).astype(float)  # onemax
        bests.append(fitness.max())
        means.append(fitness.mean())
        pop = next_generation(pop, fitness, cfg, rng)
    assert all(b1 >= b0 for b0, b1 in itertools.pairwise(bests)), bests
    assert bests[-1] >= bests[0] + 20, bests
    assert means[-1] >= means[0] + 20, means


def test_without_elitism_onemax_best_can_decrease():
    """The monotonicity above is the elitism's doing: with elitism 0 and strong mutation
    the best is lost at some generation."""
    rng = np.random.default_rng(2025)
    cfg = GAConfig(tournament_size=3, crossover_rate=0.2, mutation_rate=0.05, elitism=0)
    pop = initial_population(30, rng)
    bests = []
    for _ in range(40):
        fitness = pop.sum(axis=1).astype(float)
        bests.append(fitness.max())
        pop = next_generation(pop, fitness, cfg, rng)
    assert any(b1 < b0 for b0, b1 in itertools.pairwise(bests))
