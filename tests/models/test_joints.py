"""models.robot.joints (the joint table, postures) and models.robot.kinematics (forward kinematics)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.robot.body import nao_body
from models.robot.joints import (
    ALL_JOINTS,
    JOINT_NAMES,
    JOINTS,
    L_HIP_YAW_PITCH,
    LOWER,
    MAX_EFFORT,
    MAX_VELOCITY,
    N_JOINTS,
    R_HIP_YAW_PITCH,
    STAND_INIT,
    UPPER,
    couple,
    joint,
    posture,
)
from models.robot.kinematics import axis_angle, link_frames, rotation_to_quat_wxyz, rpy_to_rotation

README = Path(__file__).resolve().parents[2] / "docs/reference/motion.md"

#: docs/reference/motion.md: NAOqi's "Body" order without the hands.
DOCUMENTED_ORDER = [
    "HeadYaw", "HeadPitch", "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll",
    "LWristYaw", "LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch",
    "LAnkleRoll", "RHipYawPitch", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch",
    "RAnkleRoll", "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw",
]  # fmt: skip

#: Aldebaran's published NAO V5 joint ranges (degrees); RKneePitch is the right knee's own.
PUBLISHED_DEG = {
    "HeadYaw": (-119.5, 119.5),
    "HeadPitch": (-38.5, 29.5),
    "LShoulderPitch": (-119.5, 119.5),
    "LShoulderRoll": (-18.0, 76.0),
    "LElbowYaw": (-119.5, 119.5),
    "LElbowRoll": (-88.5, -2.0),
    "LWristYaw": (-104.5, 104.5),
    "LHipYawPitch": (-65.62, 42.44),
    "LHipRoll": (-21.74, 45.29),
    "LHipPitch": (-88.0, 27.73),
    "LKneePitch": (-5.29, 121.04),
    "LAnklePitch": (-68.15, 52.86),
    "LAnkleRoll": (-22.79, 44.06),
    "RHipYawPitch": (-65.62, 42.44),
    "RHipRoll": (-45.29, 21.74),
    "RHipPitch": (-88.0, 27.73),
    "RKneePitch": (-5.90, 121.47),
    "RAnklePitch": (-67.97, 53.40),
    "RAnkleRoll": (-44.06, 22.80),
    "RShoulderPitch": (-119.5, 119.5),
    "RShoulderRoll": (-76.0, 18.0),
    "RElbowYaw": (-119.5, 119.5),
    "RElbowRoll": (2.0, 88.5),
    "RWristYaw": (-104.5, 104.5),
}

# NAO link lengths (m), Aldebaran "H25 - Links".
HIP_OFFSET_Z, HIP_OFFSET_Y, THIGH, TIBIA = 0.085, 0.050, 0.100, 0.1029
SHOULDER_OFFSET_Y, SHOULDER_OFFSET_Z, ELBOW_OFFSET_Y = 0.098, 0.100, 0.015
UPPER_ARM, LOWER_ARM, NECK_OFFSET_Z = 0.105, 0.05595, 0.1265


def idx(name: str) -> int:
    return DOCUMENTED_ORDER.index(name)


# --- the joint table -------------------------------------------------------------------


def test_joint_counts():
    assert len(ALL_JOINTS) == 26
    assert len({j.name for j in ALL_JOINTS}) == 26
    assert len(JOINT_NAMES) == 24 == N_JOINTS == len(JOINTS)
    assert {"LHand", "RHand"} <= {j.name for j in ALL_JOINTS}
    assert "LHand" not in JOINT_NAMES
    assert "RHand" not in JOINT_NAMES
    assert set(JOINT_NAMES) == {j.name for j in ALL_JOINTS} - {"LHand", "RHand"}


def test_documented_order():
    assert list(JOINT_NAMES) == DOCUMENTED_ORDER
    assert [j.name for j in JOINTS] == DOCUMENTED_ORDER
    assert L_HIP_YAW_PITCH == 7
    assert R_HIP_YAW_PITCH == 13


def test_the_reference_lists_the_same_order():
    text = README.read_text("utf-8")
    m = re.search(r"without the\s+hands:\s*`([^`]*)`", text)
    assert m, "docs/reference/motion.md no longer lists the joint order"
    assert m.group(1).split() == list(JOINT_NAMES)


def test_arrays_are_in_joint_order():
    for i, j in enumerate(JOINTS):
        assert LOWER[i] == j.lower
        assert UPPER[i] == j.upper
        assert MAX_VELOCITY[i] == j.max_velocity
        assert MAX_EFFORT[i] == j.max_effort
        assert joint(j.name) is j
    assert LOWER.shape == UPPER.shape == (24,)


def test_limits_are_ordered():
    assert (LOWER < UPPER).all()
    assert (MAX_VELOCITY > 0).all()
    assert (MAX_EFFORT > 0).all()


@pytest.mark.parametrize("name", DOCUMENTED_ORDER)
def test_limits_are_the_published_ones(name):
    lo, hi = PUBLISHED_DEG[name]
    i = idx(name)
    assert math.degrees(LOWER[i]) == pytest.approx(lo, abs=0.02)
    assert math.degrees(UPPER[i]) == pytest.approx(hi, abs=0.02)


def test_hip_yaw_pitch_limits_are_shared():
    assert LOWER[L_HIP_YAW_PITCH] == LOWER[R_HIP_YAW_PITCH]
    assert UPPER[L_HIP_YAW_PITCH] == UPPER[R_HIP_YAW_PITCH]


def test_joint_lookup():
    assert joint("LHand").name == "LHand"
    assert joint("RKneePitch").lower == pytest.approx(-0.10297)
    with pytest.raises(KeyError):
        joint("LToe")


def test_stand_init_within_limits():
    assert STAND_INIT.shape == (24,)
    assert (STAND_INIT >= LOWER).all()
    assert (STAND_INIT <= UPPER).all()


def test_stand_init_values():
    expected = {
        "HeadYaw": 0.0, "HeadPitch": 0.0, "LShoulderPitch": 1.4, "LShoulderRoll": 0.3,
        "LElbowYaw": -1.39, "LElbowRoll": -1.01, "LWristYaw": 0.0, "LHipYawPitch": 0.0,
        "LHipRoll": 0.0, "LHipPitch": -0.45, "LKneePitch": 0.7, "LAnklePitch": -0.35,
        "LAnkleRoll": 0.0, "RHipYawPitch": 0.0, "RHipRoll": 0.0, "RHipPitch": -0.45,
        "RKneePitch": 0.7, "RAnklePitch": -0.35, "RAnkleRoll": 0.0, "RShoulderPitch": 1.4,
        "RShoulderRoll": -0.3, "RElbowYaw": 1.39, "RElbowRoll": 1.01, "RWristYaw": 0.0,
    }  # fmt: skip
    for name, value in expected.items():
        assert STAND_INIT[idx(name)] == pytest.approx(value, abs=1e-6), name


@pytest.mark.parametrize("name", ["StandInit", "Stand", "StandZero", "Crouch"])
def test_postures_are_valid(name):
    q = posture(name)
    assert q.shape == (24,)
    assert (q >= LOWER).all()
    assert (q <= UPPER).all()
    assert q[R_HIP_YAW_PITCH] == q[L_HIP_YAW_PITCH]


def test_crouch_bends_the_knees():
    q = posture("Crouch")
    assert q[idx("LKneePitch")] == pytest.approx(2.11, abs=1e-6)
    assert q[idx("RKneePitch")] == pytest.approx(2.11, abs=1e-6)


def test_couple_copies_left_hip_yaw_pitch_without_touching_input():
    q = STAND_INIT.copy()
    q[7] = -0.3
    q[13] = 0.2
    before = q.copy()
    out = couple(q)
    np.testing.assert_array_equal(q, before)
    assert out is not q
    assert out[13] == -0.3
    assert out[7] == -0.3
    np.testing.assert_array_equal(np.delete(out, 13), np.delete(before, 13))


def test_couple_works_on_batches():
    q = np.zeros((4, 24))
    q[:, 7] = [0.1, 0.2, 0.3, 0.4]
    out = couple(q)
    np.testing.assert_array_equal(out[:, 13], [0.1, 0.2, 0.3, 0.4])
    assert (q[:, 13] == 0).all()


def test_parents_come_before_children():
    seen = {"torso"}
    for j in JOINTS:
        assert j.parent in seen, j.name
        seen.add(j.child)


# --- kinematics ------------------------------------------------------------------------


def test_zero_pose_ankles():
    f = link_frames(np.zeros(24))
    z = -(HIP_OFFSET_Z + THIGH + TIBIA)
    assert z == pytest.approx(-0.2879)
    np.testing.assert_allclose(f["l_ankle"].position, [0.0, HIP_OFFSET_Y, z], atol=1e-6)
    np.testing.assert_allclose(f["r_ankle"].position, [0.0, -HIP_OFFSET_Y, z], atol=1e-6)
    np.testing.assert_allclose(f["torso"].position, [0.0, 0.0, 0.0], atol=1e-12)


def test_zero_pose_wrists_and_head():
    f = link_frames(np.zeros(24))
    x, y = UPPER_ARM + LOWER_ARM, SHOULDER_OFFSET_Y + ELBOW_OFFSET_Y
    np.testing.assert_allclose(f["l_wrist"].position, [x, y, SHOULDER_OFFSET_Z], atol=1e-6)
    np.testing.assert_allclose(f["r_wrist"].position, [x, -y, SHOULDER_OFFSET_Z], atol=1e-6)
    np.testing.assert_allclose(f["Head"].position, [0.0, 0.0, NECK_OFFSET_Z], atol=1e-6)


def test_zero_pose_frames_are_unrotated():
    for name, frame in link_frames(np.zeros(24)).items():
        np.testing.assert_allclose(frame.rotation, np.eye(3), atol=1e-12, err_msg=name)


def test_all_links_present():
    f = link_frames(STAND_INIT)
    assert len(f) == 25
    assert set(f) == set(nao_body().links)


def test_knee_bend_moves_the_ankle_back():
    # LKneePitch +90 deg: the tibia (0, 0, -0.1029) turns about +y to (-0.1029, 0, 0).
    q = np.zeros(24)
    q[idx("LKneePitch")] = math.pi / 2
    f = link_frames(q)
    np.testing.assert_allclose(
        f["l_ankle"].position, [-TIBIA, HIP_OFFSET_Y, -(HIP_OFFSET_Z + THIGH)], atol=1e-6
    )
    # The right leg did not move.
    np.testing.assert_allclose(f["r_ankle"].position, [0.0, -0.05, -0.2879], atol=1e-6)


def test_shoulder_pitch_lowers_the_arm():
    # LShoulderPitch +90 deg: the arm that pointed forward points down.
    q = np.zeros(24)
    q[idx("LShoulderPitch")] = math.pi / 2
    f = link_frames(q)
    y = SHOULDER_OFFSET_Y + ELBOW_OFFSET_Y
    np.testing.assert_allclose(f["LElbow"].position, [0.0, y, 0.1 - UPPER_ARM], atol=1e-6)
    np.testing.assert_allclose(
        f["l_wrist"].position, [0.0, y, 0.1 - UPPER_ARM - LOWER_ARM], atol=1e-6
    )


def test_head_yaw_turns_only_the_head():
    q = np.zeros(24)
    q[idx("HeadYaw")] = 0.7
    f = link_frames(q)
    np.testing.assert_allclose(f["Head"].position, [0.0, 0.0, NECK_OFFSET_Z], atol=1e-9)
    np.testing.assert_allclose(f["Head"].rotation, axis_angle(np.array([0, 0, 1.0]), 0.7))
    np.testing.assert_allclose(f["l_ankle"].rotation, np.eye(3), atol=1e-12)


def test_link_frames_couple_the_hips():
    q = np.zeros(24)
    q[7] = -0.5
    q[13] = 0.3  # ignored: the right hip follows the left
    f = link_frames(q)
    p = couple(q)
    g = link_frames(p)
    np.testing.assert_allclose(f["r_ankle"].position, g["r_ankle"].position, atol=1e-12)
    assert not np.allclose(f["r_ankle"].position, link_frames(np.zeros(24))["r_ankle"].position)
    assert q[13] == 0.3  # input untouched


def test_stand_init_feet_are_level_and_symmetric():
    f = link_frames(STAND_INIT)
    left, right = f["l_ankle"].position, f["r_ankle"].position
    assert left[1] == pytest.approx(-right[1], abs=1e-9)
    assert left[2] == pytest.approx(right[2], abs=1e-9)
    # Net pitch hip + knee + ankle = -0.45 + 0.7 - 0.35 = -0.1 rad about y.
    np.testing.assert_allclose(
        f["l_ankle"].rotation, axis_angle(np.array([0, 1.0, 0]), -0.1), atol=1e-6
    )


def test_total_mass():
    assert nao_body().total_mass == pytest.approx(5.30535, abs=1e-6)


unit = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)


@settings(max_examples=60, deadline=None)
@given(unit, st.floats(-10.0, 10.0))
def test_axis_angle_is_a_rotation(axis, angle):
    r = axis_angle(np.array(axis), angle)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    a = np.array(axis) / np.linalg.norm(axis)
    np.testing.assert_allclose(r @ a, a, atol=1e-12)  # the axis stays put
    assert np.trace(r) == pytest.approx(1 + 2 * math.cos(angle), abs=1e-12)


def test_axis_angle_by_hand():
    rz = axis_angle(np.array([0, 0, 2.0]), math.pi / 2)  # axis need not be unit
    np.testing.assert_allclose(rz @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    ry = axis_angle(np.array([0, 1.0, 0]), math.pi / 2)
    np.testing.assert_allclose(ry @ [0, 0, 1], [1, 0, 0], atol=1e-12)
    rx = axis_angle(np.array([1.0, 0, 0]), math.pi / 2)
    np.testing.assert_allclose(rx @ [0, 1, 0], [0, 0, 1], atol=1e-12)


def test_quaternion_and_rpy_by_hand():
    q = rotation_to_quat_wxyz(axis_angle(np.array([0, 0, 1.0]), 0.8))
    np.testing.assert_allclose(q, [math.cos(0.4), 0, 0, math.sin(0.4)], atol=1e-12)
    q = rotation_to_quat_wxyz(axis_angle(np.array([1.0, 0, 0]), -0.6))
    np.testing.assert_allclose(q, [math.cos(0.3), -math.sin(0.3), 0, 0], atol=1e-12)
    r = rpy_to_rotation((0.0, 0.0, math.pi / 2))
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    # Roll first, then pitch (fixed axes): (0, 1, 0) -roll 90-> (0, 0, 1) -pitch 90-> (1, 0, 0)
    r = rpy_to_rotation((math.pi / 2, math.pi / 2, 0.0))
    np.testing.assert_allclose(r @ [0, 1, 0], [1, 0, 0], atol=1e-12)
