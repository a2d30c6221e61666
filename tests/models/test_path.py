"""An episode's sparse path: the support margin's geometry, the engines' disagreement,
where samples fall and how a path arriving from another process is checked."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.task.episode import Episode
from models.task.path import (
    NO_SUPPORT,
    SAMPLES,
    checked,
    disagreement,
    min_margin,
    sample_ticks,
    support_margin,
)

FAST = settings(max_examples=80, deadline=None, database=None)
#: Two feet side by side: a 0.16 m by 0.20 m rectangle of contact corners.
FEET = np.array([[x, y, 0.0] for x in (-0.06, 0.10) for y in (-0.10, -0.02, 0.02, 0.10)])


def test_inside_the_feet_the_margin_is_the_distance_to_the_nearest_edge():
    assert support_margin((0.0, 0.0), FEET) == pytest.approx(0.06)
    assert support_margin((0.08, 0.05), FEET) == pytest.approx(0.02)


def test_outside_the_margin_is_minus_the_distance_to_the_hull():
    assert support_margin((0.15, 0.0), FEET) == pytest.approx(-0.05)
    assert support_margin((0.13, 0.14), FEET) == pytest.approx(-0.05)  # past a corner: 3-4-5


def test_one_foot_edge_or_none_has_no_inside():
    edge = FEET[:4]  # the four heel points on one line
    assert support_margin((-0.06, 0.0), edge) == 0.0
    assert support_margin((0.0, 0.0), edge) == pytest.approx(-0.06)
    assert support_margin((0.3, 0.4), FEET[:1]) == pytest.approx(-math.hypot(0.36, 0.5))
    assert support_margin((0.0, 0.0), np.empty((0, 3))) == -NO_SUPPORT


@FAST
@given(
    x=st.floats(-0.5, 0.5),
    y=st.floats(-0.5, 0.5),
    w=st.floats(0.01, 0.3),
    h=st.floats(0.01, 0.3),
)
def test_for_any_rectangle_the_margin_is_the_signed_box_distance(x, y, w, h):
    box = np.array([[0, 0], [w, 0], [w, h], [0, h], [w / 2, 0], [w, h / 3]])  # extra edge points
    inside = 0 <= x <= w and 0 <= y <= h
    if inside:
        expected = min(x, w - x, y, h - y)
    else:
        expected = -math.hypot(max(0.0 - x, 0.0, x - w), max(0.0 - y, 0.0, y - h))
    assert support_margin((x, y), box) == pytest.approx(max(expected, -NO_SUPPORT), abs=1e-9)


def test_samples_spread_evenly_over_the_playback_and_end_at_its_end():
    ticks = sample_ticks(2000)
    assert len(ticks) == SAMPLES and ticks[-1] == 2000
    assert set(np.diff(ticks)) == {2000 // SAMPLES}
    assert sample_ticks(3) == [1, 2, 3] and sample_ticks(0) == []


def test_disagreement_is_the_rms_gap_over_the_samples_both_reached():
    a = [(10.0, 0.0, 0.0, 0.05)] * 4
    b = [(13.0, 0.03, 0.04, 0.05)] * 2  # fell halfway: two samples in common
    assert disagreement(a, b) == pytest.approx((0.05, 3.0))
    assert disagreement(a, a) == (0.0, 0.0)
    assert all(math.isnan(v) for v in disagreement(a, []))
    assert min_margin(a) == 0.05 and math.isnan(min_margin([]))


def test_a_path_survives_the_wire_and_a_malformed_one_is_named():
    path = ((12.5, 0.01, -0.02, 0.061), (40.0, 0.05, 0.0, -0.01))
    ep = Episode("mujoco", 500.0, 5.0, False, "", 0.3, 0.0, 40.0, 2500, 0.1, path=path)
    assert Episode.from_dict(ep.to_dict()) == ep
    assert Episode.from_dict({k: v for k, v in ep.to_dict().items() if k != "path"}).path == ()
    with pytest.raises(InputError, match=r"path\[1\]: must be"):
        checked([[1.0, 0.0, 0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(InputError, match=r"path\[0\] margin"):
        checked([[1.0, 0.0, 0.0, 3.0]])
    with pytest.raises(InputError, match="at most"):
        checked([[1.0, 0.0, 0.0, 0.0]] * (10 * SAMPLES + 1))
    assert checked([]) == () and checked([[1, 0, 0, 0]]) == ((1.0, 0.0, 0.0, 0.0),)
    for bad, named in [
        (True, "tilt_deg: True is not a number"),
        (float("nan"), "tilt_deg: nan is not a number"),
        (10**400, "tilt_deg: .* is not a number"),
        ("1", "tilt_deg: '1' is not a number"),
        (181.0, r"tilt_deg: 181.0 is outside"),
    ]:
        with pytest.raises(InputError, match=rf"path\[1\] {named}"):
            checked([[1.0, 0.0, 0.0, 0.0], [bad, 0.0, 0.0, 0.0]])
