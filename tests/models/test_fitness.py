"""models.task.fitness.kick_fitness: 100 t, or (1 + d) 100 t when the ball moved forward."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.task.fitness import kick_fitness


@pytest.mark.parametrize(
    ("t", "d", "expected"),
    [
        (5.0, 0.0, 500.0),  # standing still for T
        (5.0, 5.0, 3000.0),  # a 5-m kick, no fall
        (2.5, 1.0, 500.0),  # (1 + 1) * 100 * 2.5
        (1.0, 0.5, 150.0),
        (0.0, 3.0, 0.0),  # fell at once
        (3.2, 0.0, 320.0),
        (4.0, 2.25, 1300.0),  # 3.25 * 400
    ],
)
def test_hand_computed_values(t, d, expected):
    assert kick_fitness(t, d) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("d", [-0.01, -1.0, -7.5])
def test_ball_moved_backwards_counts_as_zero(d):
    assert kick_fitness(5.0, d) == pytest.approx(500.0)
    assert kick_fitness(2.0, d) == pytest.approx(200.0)


@pytest.mark.parametrize("t", [-0.01, -5.0])
def test_negative_upright_time_raises(t):
    with pytest.raises(ValueError, match="upright"):
        kick_fitness(t, 1.0)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 5.0), st.floats(0.0, 10.0), st.floats(0.0, 10.0))
def test_more_ball_travel_never_scores_less(t, d1, d2):
    lo, hi = sorted((d1, d2))
    assert kick_fitness(t, lo) <= kick_fitness(t, hi)
    # Never below standing upright for the same time.
    assert kick_fitness(t, lo) >= 100.0 * t - 1e-9


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 5.0), st.floats(0.0, 5.0), st.floats(-10.0, 10.0))
def test_longer_upright_never_scores_less(t1, t2, d):
    lo, hi = sorted((t1, t2))
    assert kick_fitness(lo, d) <= kick_fitness(hi, d)


def test_cases_meet_at_zero_travel():
    assert kick_fitness(3.0, 0.0) == kick_fitness(3.0, -0.0) == kick_fitness(3.0, -1e-9)
    assert kick_fitness(3.0, 1e-9) == pytest.approx(300.0, abs=1e-5)


def test_the_fitness_t_is_the_share_of_the_playback_stood_in_seconds_of_t():
    from models.motion.speed import Playback

    paper = Playback(5.0)
    assert [paper.credited_time(w) for w in (0.0, 2.5, 5.0, 9.0)] == [0.0, 2.5, 5.0, 5.0]
    slowed = Playback(5.0, 0.25, 1.0)  # 20 s of motion, then 1 s held
    assert slowed.credited_time(21.0) == 5.0  # stood through: all of T
    assert slowed.credited_time(20.0) == pytest.approx(5.0 * 20 / 21)  # fell as it ended
    assert slowed.credited_time(10.5) == pytest.approx(2.5)
