"""models.motion.timeline: StandInit -> 1 (d1) -> 2 (d2) -> 3 (d3) -> 4 (d4) -> 1 (d1) -> 2 ...

Each segment is a + (b - a)(3 s^2 - 2 s^3). Knot times below are hand-added sums of the
durations (0.3, 0.5, 0.7, 1.1).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.motion.keyframes import Motion, sample_kick
from models.motion.timeline import Timeline
from models.robot.joints import JOINT_NAMES, LOWER, STAND_INIT, UPPER

J = {name: i for i, name in enumerate(JOINT_NAMES)}
D = (0.3, 0.5, 0.7, 1.1)
#: (time, pose index: -1 = StandInit, 0..3 = keyframe 1..4)
KNOTS = [(0.0, -1), (0.3, 0), (0.8, 1), (1.5, 2), (2.6, 3), (2.9, 0), (3.4, 1), (4.1, 2), (5.2, 3)]


def make_motion(durations=D) -> Motion:
    fracs = (0.2, 0.4, 0.65, 0.9)
    kf = np.array([LOWER + f * (UPPER - LOWER) for f in fracs])
    return Motion(kf, np.array(durations, dtype=float))


M = make_motion()
POSES = {-1: STAND_INIT, 0: M.keyframes[0], 1: M.keyframes[1], 2: M.keyframes[2], 3: M.keyframes[3]}


def at(tl: Timeline, t: float) -> np.ndarray:
    out = tl.sample(np.array([t]))
    assert out.shape == (1, 24)
    return out[0]


def test_starts_at_stand_init():
    np.testing.assert_allclose(at(Timeline(M), 0.0), STAND_INIT, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("t", "pose"), KNOTS)
def test_knots_are_reached_at_their_times(t, pose):
    np.testing.assert_allclose(at(Timeline(M), t), POSES[pose], rtol=0, atol=1e-9)


def test_vectorised_sample_matches_knots():
    times = np.array([t for t, _ in KNOTS])
    out = Timeline(M).sample(times)
    assert out.shape == (len(KNOTS), 24)
    for row, (_, pose) in zip(out, KNOTS, strict=True):
        np.testing.assert_allclose(row, POSES[pose], rtol=0, atol=1e-9)


def test_sample_accepts_unsorted_times():
    tl = Timeline(M)
    times = np.array([2.6, 0.0, 0.8, 0.3])
    out = tl.sample(times)
    for row, pose in zip(out, (3, -1, 1, 0), strict=True):
        np.testing.assert_allclose(row, POSES[pose], rtol=0, atol=1e-9)


def test_cycle_4_to_1_takes_d1_not_d4():
    # Halfway from keyframe 4 (t = 2.6) back to 1 is 2.6 + 0.3/2 = 2.75.
    tl = Timeline(M)
    np.testing.assert_allclose(at(tl, 2.75), (M.keyframes[3] + M.keyframes[0]) / 2, atol=1e-9)
    # Halfway from 1 (2.9) to 2 is 2.9 + 0.25.
    np.testing.assert_allclose(at(tl, 3.15), (M.keyframes[0] + M.keyframes[1]) / 2, atol=1e-9)


@pytest.mark.parametrize(
    ("t0", "a", "b", "d"),
    [
        (0.0, -1, 0, 0.3),
        (0.3, 0, 1, 0.5),
        (0.8, 1, 2, 0.7),
        (1.5, 2, 3, 1.1),
        (2.6, 3, 0, 0.3),
        (5.2, 3, 0, 0.3),
    ],
)
def test_segment_midpoint_is_the_average_and_quarter_follows_the_cubic(t0, a, b, d):
    tl = Timeline(M)
    pa, pb = POSES[a], POSES[b]
    np.testing.assert_allclose(at(tl, t0 + d / 2), (pa + pb) / 2, rtol=0, atol=1e-9)
    # 3 (1/4)^2 - 2 (1/4)^3 = 3/16 - 2/64 = 0.15625; at 3/4: 1 - 0.15625.
    np.testing.assert_allclose(at(tl, t0 + d / 4), pa + (pb - pa) * 0.15625, atol=1e-9)
    np.testing.assert_allclose(at(tl, t0 + 3 * d / 4), pa + (pb - pa) * 0.84375, atol=1e-9)


@pytest.mark.parametrize(("t", "_pose"), KNOTS[1:])
def test_velocity_is_zero_at_every_knot(t, _pose):
    tl = Timeline(M)
    h = 1e-6
    v = (at(tl, t + h) - at(tl, t - h)) / (2 * h)
    assert np.abs(v).max() < 1e-3


def test_velocity_is_zero_at_the_start():
    tl = Timeline(M)
    h = 1e-6
    assert np.abs((at(tl, h) - at(tl, 0.0)) / h).max() < 1e-3


def test_velocity_is_not_zero_between_knots():
    tl = Timeline(M)
    h = 1e-6
    v = (at(tl, 0.8 + 0.35 + h) - at(tl, 0.8 + 0.35 - h)) / (2 * h)
    # Peak of the cubic: 1.5 |b - a| / d at the midpoint.
    expected = 1.5 * (M.keyframes[2] - M.keyframes[1]) / 0.7
    np.testing.assert_allclose(v, expected, rtol=1e-5)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 12.0))
def test_samples_stay_between_the_segment_ends(t):
    # Every pose here lies inside the joint limits, so every sample must too.
    out = at(Timeline(M), t)
    assert (out >= LOWER - 1e-12).all()
    assert (out <= UPPER + 1e-12).all()


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 8.0), st.sampled_from([0.5, 0.25, 1.0, 0.8]))
def test_speed_stretches_time(t, speed):
    slow, fast = Timeline(M, speed=speed), Timeline(M)
    np.testing.assert_allclose(at(slow, t / speed), at(fast, t), rtol=0, atol=1e-9)


def test_half_speed_doubles_knot_times():
    tl = Timeline(M, speed=0.5)
    for t, pose in KNOTS:
        np.testing.assert_allclose(at(tl, 2 * t), POSES[pose], rtol=0, atol=1e-9)
    # Not yet at keyframe 1 at the full-speed time.
    assert not np.allclose(at(tl, 0.3), POSES[0], atol=1e-3)
    times = [k.time for k in tl.knots(5.0)]
    assert times == pytest.approx([0.0, 0.6, 1.6, 3.0, 5.2])


@pytest.mark.parametrize("speed", [0.0, -0.5, 1.0001, 2.0, float("nan")])
def test_speed_outside_range_raises(speed):
    with pytest.raises(InputError, match="speed"):
        Timeline(M, speed=speed)


def test_speed_one_is_allowed():
    assert Timeline(M, speed=1.0).period == pytest.approx(2.6)


def test_knots_until():
    tl = Timeline(M)
    knots = tl.knots(2.0)
    assert [k.time for k in knots] == pytest.approx([0.0, 0.3, 0.8, 1.5, 2.6])
    for knot, pose in zip(knots, (-1, 0, 1, 2, 3), strict=True):
        np.testing.assert_array_equal(knot.pose, POSES[pose])
    longer = tl.knots(3.0)
    assert [k.time for k in longer] == pytest.approx([0.0, 0.3, 0.8, 1.5, 2.6, 2.9, 3.4])
    np.testing.assert_array_equal(longer[5].pose, POSES[0])
    np.testing.assert_array_equal(longer[6].pose, POSES[1])


def test_knots_until_zero_is_only_the_start():
    knots = Timeline(M).knots(0.0)
    assert len(knots) == 1
    assert knots[0].time == 0.0
    np.testing.assert_array_equal(knots[0].pose, STAND_INIT)


def test_knots_until_exactly_a_knot_time_ends_there():
    knots = Timeline(M).knots(0.8)
    assert [k.time for k in knots] == pytest.approx([0.0, 0.3, 0.8])


def test_knots_agree_with_sample():
    tl = Timeline(sample_kick(), speed=0.5)
    for knot in tl.knots(12.0):
        np.testing.assert_allclose(at(tl, knot.time), knot.pose, rtol=0, atol=1e-9)


def test_custom_start_pose():
    start = STAND_INIT.copy()
    start[J["HeadYaw"]] = 0.4
    tl = Timeline(M, start=start)
    assert at(tl, 0.0)[J["HeadYaw"]] == pytest.approx(0.4)
    # After the first keyframe the start no longer matters.
    np.testing.assert_allclose(at(tl, 1.0), at(Timeline(M), 1.0), atol=1e-12)


def _single_change(frame: int, name: str, value: float, durations) -> Motion:
    kf = np.tile(STAND_INIT, (4, 1))
    kf[frame, J[name]] = value
    return Motion(kf, np.array(durations, dtype=float))


def test_peak_velocity_hand_made():
    # HeadYaw only moves in keyframe 3: 2 -> 3 is 1 rad in d3 = 0.25 s, 3 -> 4 is 1 rad in
    # d4 = 1.0 s, so the peak is 1.5 * 1 / 0.25 = 6 rad/s.
    m = _single_change(2, "HeadYaw", 1.0, (0.5, 0.5, 0.25, 1.0))
    peak = Timeline(m).peak_velocity()
    assert peak.shape == (24,)
    assert peak[J["HeadYaw"]] == pytest.approx(6.0)
    others = np.delete(peak, J["HeadYaw"])
    np.testing.assert_allclose(others, 0.0, atol=1e-12)
    assert Timeline(m, speed=0.5).peak_velocity()[J["HeadYaw"]] == pytest.approx(3.0)


def test_peak_velocity_wrap_segment_uses_d1():
    # Keyframe 4 alone differs: 3 -> 4 is 0.6 rad in d4 = 1.0 (0.9 rad/s peak), 4 -> 1 is
    # 0.6 rad in d1 = 0.2 (4.5 rad/s peak).
    m = _single_change(3, "HeadYaw", 0.6, (0.2, 0.5, 0.5, 1.0))
    assert Timeline(m).peak_velocity()[J["HeadYaw"]] == pytest.approx(4.5)


def test_peak_velocity_first_segment_from_start():
    # All four keyframes bend the knee to 1.5 (StandInit 0.7): only start -> 1 moves it,
    # 0.8 rad in d1 = 0.4 s: 1.5 * 0.8 / 0.4 = 3 rad/s.
    kf = np.tile(STAND_INIT, (4, 1))
    kf[:, J["LKneePitch"]] = 1.5
    m = Motion(kf, np.array([0.4, 0.1, 0.1, 0.1]))
    assert Timeline(m).peak_velocity()[J["LKneePitch"]] == pytest.approx(3.0)


def test_peak_velocity_matches_the_sampled_timeline():
    tl = Timeline(sample_kick())
    t = np.linspace(0.0, 2 * tl.period + tl.durations[0], 40001)
    q = tl.sample(t)
    numeric = np.abs(np.diff(q, axis=0) / np.diff(t)[:, None]).max(axis=0)
    np.testing.assert_allclose(numeric, tl.peak_velocity(), rtol=2e-3, atol=1e-9)
