"""models.robot.actuators: the one servo law, its constants from the motor data, and the
rotor inertia as the engines carry it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from models.robot.actuators import (
    joint_inertias,
    rotor_disc,
    servo_model,
    unstable_joints,
    with_rotor_discs,
)
from models.robot.body import World
from models.robot.joints import JOINT_NAMES, JOINTS, MAX_EFFORT, MAX_VELOCITY, STAND_INIT
from models.task.settings import Servo

NOMINAL = servo_model(Servo())
J = {n: i for i, n in enumerate(JOINT_NAMES)}
LEGS_NOT_WRISTS = [i for i, n in enumerate(JOINT_NAMES) if "Wrist" not in n]


def test_the_motor_data_give_the_urdf_velocity_limits():
    """No-load speed through the reduction is each joint's published velocity limit: the
    joint-to-motor mapping is the right one (the wrists have no motor data)."""
    np.testing.assert_allclose(
        NOMINAL.omega0[LEGS_NOT_WRISTS], MAX_VELOCITY[LEGS_NOT_WRISTS], rtol=5e-3
    )


def test_constants_are_physical_and_reach_the_cap():
    s = NOMINAL
    assert (s.kp > 0).all() and (s.kd > 0).all() and (s.armature > 0).all()
    np.testing.assert_allclose(s.cap, MAX_EFFORT)
    assert (s.stall >= s.cap).all()  # the cap is reachable at rest
    # Legs: RE-Max 24 through 201.3 (type A) at 70 % efficiency.
    assert s.stall[J["LHipRoll"]] == pytest.approx(0.7 * 0.0595 * 201.3)
    assert s.kd[J["LHipRoll"]] == pytest.approx(s.stall[J["LHipRoll"]] / s.omega0[J["LHipRoll"]])
    assert s.armature[J["LKneePitch"]] == pytest.approx(4.4e-7 * 130.85**2)


def test_below_saturation_the_law_is_pd_minus_friction():
    s, n = NOMINAL, len(JOINTS)
    ref, q, qd = np.full(n, 0.01), np.zeros(n), np.full(n, 0.1)
    expected = s.kp * 0.01 - s.kd * 0.1 - s.friction * 0.1
    np.testing.assert_allclose(s.torque(ref, q, qd), expected)


def test_torque_follows_the_motor_line_and_never_passes_the_cap():
    s, n = NOMINAL, len(JOINTS)
    far = np.full(n, 2.0)
    at_rest = s.torque(far, np.zeros(n), np.zeros(n))
    np.testing.assert_allclose(at_rest, s.cap)
    half = s.omega0 / 2  # at half the no-load speed the motor has half its stall torque
    moving = s.torque(far, np.zeros(n), half) + s.friction * half
    np.testing.assert_allclose(moving, np.minimum(s.cap, s.stall / 2))
    flat_out = s.torque(far, np.zeros(n), s.omega0 * 1.5) + s.friction * s.omega0 * 1.5
    np.testing.assert_allclose(flat_out, 0.0, atol=1e-12)


@given(
    st.lists(st.floats(-3, 3), min_size=24, max_size=24),
    st.lists(st.floats(-30, 30), min_size=24, max_size=24),
)
def test_the_servo_torque_is_bounded_for_any_state(error, speed):
    s = NOMINAL
    qd = np.array(speed)
    tau = s.torque(np.array(error), np.zeros(24), qd) + s.friction * qd
    assert (np.abs(tau) <= s.cap + 1e-12).all()


def test_scales_act_where_they_say():
    soft = servo_model(Servo(stiffness_scale=0.5, damping_scale=2.0, torque_scale=0.8))
    np.testing.assert_allclose(soft.kp, NOMINAL.kp * 0.5)
    np.testing.assert_allclose(soft.kd, NOMINAL.kd * 2.0)
    np.testing.assert_allclose(soft.cap, NOMINAL.cap * 0.8)
    np.testing.assert_allclose(soft.stall, NOMINAL.stall * 0.8)
    heavy = servo_model(Servo(armature_scale=2.0))
    np.testing.assert_allclose(heavy.armature, NOMINAL.armature * 2.0)


def test_the_rotor_disc_is_a_valid_inertia_with_the_armature_about_the_axis():
    axis = (0.0, 0.707106, -0.707106)
    d = rotor_disc(axis, 0.01)
    u = np.array(axis) / np.linalg.norm(axis)
    assert u @ d @ u == pytest.approx(0.01)
    eig = np.linalg.eigvalsh(d)
    assert eig.min() > 0 and eig[0] + eig[1] >= eig[2] - 1e-15  # triangle inequality


def test_with_rotor_discs_adds_inertia_and_no_mass():
    world = World()
    heavy = with_rotor_discs(world, NOMINAL.armature)
    assert heavy.body.total_mass == pytest.approx(world.body.total_mass)
    knee = JOINTS[J["LKneePitch"]]
    u = np.array(knee.axis)
    added = u @ (heavy.body.links[knee.child].inertia - world.body.links[knee.child].inertia) @ u
    assert added == pytest.approx(NOMINAL.armature[J["LKneePitch"]])


@pytest.mark.world
def test_joint_inertias_are_what_mujoco_computes():
    """The subtree inertia each servo drives, from the body alone, is the diagonal of
    MuJoCo's joint-space mass matrix at the same pose."""
    import mujoco

    from models.robot.mjcf import mjcf
    from models.task.settings import default_settings

    world = World()
    start = world.start_pose()
    model = mujoco.MjModel.from_xml_string(mjcf(world, start, default_settings("mujoco")))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    mine = joint_inertias(world.body, NOMINAL.armature, start.joints)
    np.testing.assert_allclose(mine, np.diag(full)[6:30], rtol=1e-6)


def test_a_step_too_long_for_the_light_wrists_is_found():
    inertia = joint_inertias(World().body, NOMINAL.armature, STAND_INIT)
    assert unstable_joints(NOMINAL, inertia, 0.005) == []
    assert unstable_joints(NOMINAL, inertia, 0.01) == ["LWristYaw", "RWristYaw"]
