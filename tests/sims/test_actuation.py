"""The shared actuator model: what every servo is asked to track."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.motion import genome
from models.motion.keyframes import Motion
from models.motion.timeline import Timeline
from models.robot.joints import L_HIP_YAW_PITCH, MAX_VELOCITY, R_HIP_YAW_PITCH, STAND_INIT
from models.task.scenario import Scenario
from models.task.settings import default_settings
from sims.task.actuation import rate_limit, reference


def test_a_slow_motion_is_passed_through_unchanged():
    q = STAND_INIT.copy()
    q[2] -= 0.5  # LShoulderPitch, 0.5 rad in 1 s: well under its limit
    motion = Motion(np.tile(q, (4, 1)), np.ones(4))
    s = default_settings("mujoco")
    ref = reference(motion, s, Scenario())
    times = np.arange(1, s.control_ticks + 1) * s.control_dt
    np.testing.assert_allclose(ref, Timeline(motion).sample(times), atol=1e-12)


def test_a_fast_motion_is_held_to_the_nao_joint_speeds():
    fast = STAND_INIT.copy()
    fast[2], fast[19] = -2.0, -2.0  # both shoulders swung 3.4 rad in 0.1 s
    motion = Motion(np.vstack([fast, STAND_INIT, fast, STAND_INIT]), np.full(4, 0.1))
    s = default_settings("bullet")
    ref = reference(motion, s, Scenario())
    steps = np.abs(np.diff(np.vstack([STAND_INIT, ref]), axis=0))
    assert (steps <= MAX_VELOCITY * s.control_dt + 1e-12).all()
    assert steps[:, 2].max() == pytest.approx(MAX_VELOCITY[2] * s.control_dt)  # limit reached


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-2, 2), min_size=1, max_size=60),
    st.floats(0.01, 0.5),
)
def test_rate_limit_never_exceeds_and_catches_up(values, step):
    targets = np.array(values)[:, None]
    out = rate_limit(targets, np.zeros(1), np.array([step]))
    moves = np.abs(np.diff(np.vstack([[0.0], out]), axis=0))
    assert (moves <= step + 1e-12).all()
    # Wherever a step was cut short, the output moved the full step towards the target.
    short = np.abs(out - targets)[:, 0] > 1e-12
    assert np.allclose(moves[short, 0], step)


def test_reference_keeps_the_hip_yaw_pitch_pair_together():
    rng = np.random.default_rng(2)
    motion = genome.decode(rng.integers(0, 2, genome.N_BITS))
    ref = reference(motion, default_settings("mujoco"), Scenario(latency=0.03))
    np.testing.assert_array_equal(ref[:, L_HIP_YAW_PITCH], ref[:, R_HIP_YAW_PITCH])


def test_the_reference_in_blocks_is_the_reference_in_one_piece(monkeypatch):
    """An episode computes its reference a block at a time (a fall saves the rest); the
    rate limit and the gear play carry over the blocks' seams exactly."""
    from models.motion.speed import Playback
    from models.task.settings import Servo
    from sims.task import actuation

    rng = np.random.default_rng(1)
    settings = default_settings("bullet").with_(servo=Servo(backlash=0.01))
    for i in range(12):
        motion = genome.decode(rng.integers(0, 2, genome.N_BITS))
        scenario = Scenario(latency=0.013 * i % 0.05)
        playback = Playback(5.0, (1.0, 0.5, 0.25)[i % 3], 1.0)
        blocks = actuation.reference(motion, settings, scenario, playback)
        with monkeypatch.context() as m:
            m.setattr(actuation, "BLOCK", 10**6)
            whole = actuation.reference(motion, settings, scenario, playback)
        assert len(blocks) == round(playback.wall_s / settings.control_dt)
        assert np.array_equal(blocks, whole)
