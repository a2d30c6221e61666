"""The behaviour descriptor of an episode: where the ball went, how far the body leaned,
how near the support's edge the centre of mass came."""

from __future__ import annotations

import pytest

from models.repertoire.descriptors import AXES, STILL_BALL_M, descriptor, grid
from models.task.episode import Episode


def episode(dx: float, dy: float, tilt: float, margins: list[float]) -> Episode:
    path = tuple((tilt, 0.0, 0.0, m) for m in margins)
    return Episode("bullet", 500.0, 5.0, False, "", dx, dy, tilt, 500, 0.1, path=path)


@pytest.mark.parametrize(
    ("dx", "dy", "direction"),
    [(0.3, 0.3, 45.0), (0.3, -0.3, -45.0), (0.5, 0.0, 0.0), (0.0, 0.4, 90.0)],
)
def test_the_direction_is_the_balls_left_positive(dx, dy, direction):
    assert descriptor(episode(dx, dy, 10.0, [0.01]))[0] == pytest.approx(direction)


def test_a_ball_that_hardly_moved_counts_as_straight():
    still = STILL_BALL_M * 0.7
    assert descriptor(episode(-still, still, 10.0, [0.01]))[0] == 0.0


def test_lean_is_the_peak_tilt_and_the_margin_the_least_over_the_path():
    assert descriptor(episode(0.3, 0.0, 17.5, [0.02, -0.03, 0.01])) == (0.0, 17.5, -0.03)


def test_an_episode_without_a_path_has_no_place():
    assert descriptor(episode(0.3, 0.0, 10.0, [])) is None


def test_the_grid_is_the_axes_cells_and_bounds():
    cells, bounds = grid()
    assert cells == [a.cells for a in AXES] and all(lo < hi for lo, hi in bounds)
