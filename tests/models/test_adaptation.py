"""The adaptation model: a Gaussian process on "robot minus gate" and a kernel-weighted
fall belief over the repertoire's descriptors choose the next play, and say when to
stop (pure: no simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import beta
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern

from models.adaptation.falls import beta_quantile
from models.adaptation.kernel import LENGTH_SCALE, NOISE_SHARE, SIGNAL_SHARE
from models.adaptation.pool import Kick, Play, best_measured, normalised
from models.adaptation.suggest import FALL_LIMIT, predictions, suggest
from models.adaptation.travel import posterior
from models.errors import InputError

#: Two close kicks to the left, one a little apart, two far to the right and leaning.
POOL = [
    Kick("left", (-40.0, 5.0, 0.01), 0.52),
    Kick("left-too", (-37.0, 6.0, 0.01), 0.50),
    Kick("middle", (0.0, 20.0, -0.03), 0.45),
    Kick("right", (40.0, 40.0, -0.07), 0.48),
    Kick("right-too", (38.0, 38.0, -0.07), 0.47),
]


def by_id(plays: list[Play]) -> dict:
    return {p.candidate: p for p in predictions(POOL, plays)}


def test_the_posterior_is_scikit_learns_with_the_same_fixed_kernel():
    rng = np.random.default_rng(3)
    pool = rng.uniform(0, 1, (12, 3))
    priors = rng.uniform(0.2, 0.8, 12)
    rows = np.array([0, 4, 4, 9])
    counted = np.array([0.1, 0.7, 0.6, 0.0])
    mean, std = posterior(pool, priors, rows, counted)
    scale = float(np.mean(priors))
    kernel = ConstantKernel((SIGNAL_SHARE * scale) ** 2, "fixed") * Matern(
        LENGTH_SCALE, "fixed", nu=2.5
    )
    gp = GaussianProcessRegressor(kernel, alpha=(NOISE_SHARE * scale) ** 2, optimizer=None)
    gp.fit(pool[rows], counted - priors[rows])
    residual, sd = gp.predict(pool, return_std=True)
    assert mean == pytest.approx(priors + residual, abs=1e-9)
    assert std == pytest.approx(sd, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.2, 50.0), st.floats(0.2, 80.0), st.floats(0.05, 0.95))
def test_the_fall_bound_is_the_betas_quantile(a, b, q):
    assert beta_quantile(q, a, b) == pytest.approx(beta.ppf(q, a, b), abs=1e-9)


def test_the_distribution_function_holds_where_rounding_puts_both_sides_past_the_flip():
    """At a = 1/3, b = 3 bisection meets an x above a's side whose 1 - x is above b's side
    too: the symmetry is taken once, not again and again."""
    a, b = 1.0 / 3.0, 3.0
    assert beta_quantile(1.0 / 3.0, a, b) == pytest.approx(beta.ppf(1.0 / 3.0, a, b), abs=1e-9)


def test_with_no_play_it_says_what_the_gate_says():
    held = by_id([])
    assert {c: p.travel_m for c, p in held.items()} == {k.candidate: k.prior_m for k in POOL}
    assert all(p.allowed for p in held.values())
    first = suggest(POOL, [])
    assert not first.stop and first.pick is not None and first.pick.candidate == "left"


def test_a_play_far_below_its_prior_drops_its_neighbours_and_sends_the_search_away():
    plays = [Play("left", 0.05, False)]
    held = by_id(plays)
    assert held["left-too"].travel_m < 0.5 * POOL[1].prior_m  # the neighbour learnt it
    assert held["right"].travel_m == pytest.approx(POOL[3].prior_m, abs=0.01)  # far: not
    low, high = held["left"].interval_m
    assert low < 0.05 < high and high - low < 0.2  # played: its interval narrowed
    nxt = suggest(POOL, plays)
    assert not nxt.stop and nxt.pick is not None and nxt.pick.candidate in ("right", "middle")


def test_a_fall_excludes_its_kick_and_the_close_ones_not_the_far_ones():
    held = by_id([Play("left", 0.3, True)])
    assert not held["left"].allowed and not held["left-too"].allowed
    assert held["right"].allowed and held["right-too"].allowed
    assert held["left"].travel_m < 0.2  # a fall counted as no travel
    nxt = suggest(POOL, [Play("left", 0.3, True)])
    assert nxt.pick is not None and nxt.pick.candidate not in ("left", "left-too")


def test_it_stops_when_the_best_measured_is_close_to_the_best_predicted():
    done = suggest(POOL, [Play("left", 0.5, False)])
    assert done.stop and "at least 90%" in done.why
    assert done.pick is not None and done.pick.candidate == "left"
    assert done.best_measured_m == 0.5 and done.plays == 1


def test_it_stops_at_the_budget_keeping_the_best_measured():
    plays = [Play("left", 0.1, False), Play("right", 0.2, False)]
    done = suggest(POOL, plays, budget=2)
    assert done.stop and done.why == "2 plays: the budget"
    assert done.pick is not None and done.pick.candidate == "right"
    assert not suggest(POOL, plays, budget=3).stop


def test_it_stops_when_no_kick_is_under_the_fall_limit():
    close = POOL[:2]
    done = suggest(close, [Play("left", 0.4, True)])
    assert done.stop and "fall limit" in done.why and done.pick is None


@pytest.mark.parametrize(
    ("kicks", "plays", "said"),
    [
        ([], [], "the pool is empty"),
        (POOL, [Play("nobody", 0.1, False)], "play 1 is of candidate 'nobody', which is not"),
        (POOL, [Play("left", 0.1, False), Play("left", math.nan, False)], "play 2 (of 'left')"),
        ([POOL[0], POOL[0]], [], "candidate 'left' is in the pool twice"),
        ([Kick("x", (1.0, math.inf, 0.0), 0.3)], [], "descriptor (1.0, inf, 0.0)"),
        ([Kick("x", (1.0, 2.0), 0.3)], [], "3 finite numbers wanted"),  # type: ignore[arg-type]
        ([Kick("x", (1.0, 2.0, 0.0), math.nan)], [], "has prior nan m"),
    ],
)
def test_bad_input_is_refused_naming_it(kicks, plays, said):
    with pytest.raises(InputError, match="adaptation: ") as refused:
        suggest(kicks, plays)
    assert said in str(refused.value)


def test_a_budget_outside_its_range_is_refused():
    with pytest.raises(InputError, match="adaptation budget: 0 is outside"):
        suggest(POOL, [], budget=0)


def test_descriptors_are_normalised_by_each_axis_range_and_clipped():
    assert normalised((0.0, 22.5, -0.03)) == pytest.approx([0.5, 0.5, 0.5])
    assert normalised((-90.0, 90.0, 1.0)) == pytest.approx([0.0, 1.0, 1.0])


def test_the_best_measured_never_is_a_kick_that_fell():
    plays = [Play("a", 0.9, True), Play("b", 0.3, False), Play("b", 0.5, False)]
    assert best_measured(plays) == ("b", pytest.approx(0.4))
    assert best_measured([Play("a", 0.9, True)]) is None


kicks = st.lists(
    st.tuples(st.floats(-45, 45), st.floats(0, 45), st.floats(-0.08, 0.02), st.floats(0, 3)),
    min_size=1,
    max_size=8,
)


@settings(max_examples=80, deadline=None)
@given(kicks, st.data(), st.integers(1, 12))
def test_a_suggestion_is_of_the_pool_never_fell_and_respects_the_budget(raw, data, budget):
    pool = [Kick(f"k{i}", (d, lean, m), prior) for i, (d, lean, m, prior) in enumerate(raw)]
    ids = [k.candidate for k in pool]
    plays = data.draw(
        st.lists(
            st.builds(Play, st.sampled_from(ids), st.floats(-0.5, 3.0), st.booleans()),
            max_size=12,
        )
    )
    s = suggest(pool, plays, budget)
    down = {p.candidate for p in plays if p.fell}
    for held in predictions(pool, plays):  # the fast test at the limit is the quantile's
        if held.candidate not in down and abs(held.p_fall_upper - FALL_LIMIT) > 1e-9:
            assert held.allowed == (held.p_fall_upper < FALL_LIMIT)
    assert s.plays == len(plays)
    if len(plays) >= budget:
        assert s.stop
    if not s.stop:
        assert s.pick is not None and s.pick.allowed
        assert s.pick.candidate not in down
    elif s.pick is not None:
        assert s.pick.candidate == (best_measured(plays) or ("", 0))[0]
