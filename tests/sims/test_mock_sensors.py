"""The mock NAO's inertial unit, foot pressure sensors and motor temperatures and currents:
the models on their own, the engines' contact and torque read-outs, and the ALMemory keys
over a real qi connection, as a NAOqi script reads them."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from models.robot.body import FOOT_LINKS
from models.robot.joints import BODY_NAMES, STAND_INIT
from models.task.scenario import Scenario
from models.task.settings import default_settings
from sims.mock_robot import body, thermal
from sims.mock_robot.sensors import (
    FSR_RECTANGLES,
    G,
    accelerometer,
    angular_velocity,
    fsr_split,
)
from tools.doubles.robot_stack import wait_for

DEV = "Device/SubDeviceList"
IMU = f"{DEV}/InertialSensor"
GYRO = [f"{IMU}/Gyroscope{a}/Sensor/Value" for a in "XYZ"]
ACC = [f"{IMU}/Accelerometer{a}/Sensor/Value" for a in "XYZ"]
ANGLE = [f"{IMU}/Angle{a}/Sensor/Value" for a in "XYZ"]
OLD_IMU = [f"{IMU}/Gyr{a}/Sensor/Value" for a in "XYZ"] + [
    f"{IMU}/Acc{a}/Sensor/Value" for a in "XYZ"
]
FSR = ("FrontLeft", "FrontRight", "RearLeft", "RearRight")
FEET = [
    [f"{DEV}/{foot}/FSR/{k}/Sensor/Value" for k in (*FSR, "TotalWeight")]
    for foot in ("LFoot", "RFoot")
]
CONTACT = ["leftFootContact", "rightFootContact", "footContact"]
WEIGHT = ["leftFootTotalWeight", "rightFootTotalWeight"]
#: A deep bow at the hips: the robot falls on its face (as in test_mock_robot.py).
BOW = {"LHipPitch": -1.2, "RHipPitch": -1.2, "LKneePitch": 0.3, "RKneePitch": 0.3}
BOW |= {"LAnklePitch": -0.2, "RAnklePitch": -0.2}


def rotation(v: list[float]) -> np.ndarray:
    """Rodrigues: the rotation by the vector ``v`` (rad)."""
    t = float(np.linalg.norm(v))
    k = np.asarray(v, float) / (t or 1.0)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K


# --- the models on their own --------------------------------------------------------------


def test_the_gyro_is_the_torso_frame_rate_right_handed_about_each_axis():
    start = rotation([0.4, -0.7, 1.2])  # an arbitrary torso attitude: rates are body-frame
    for axis in range(3):
        for rate in (0.8, -2.5):
            turn = np.zeros(3)
            turn[axis] = rate * 0.01
            measured = angular_velocity(start, start @ rotation(list(turn)), 0.01)
            np.testing.assert_allclose(measured, turn / 0.01, atol=1e-9)


def test_the_accelerometer_reads_minus_the_specific_force_as_a_nao_does():
    g = np.array([0.0, 0.0, -G])
    np.testing.assert_allclose(accelerometer(np.eye(3), np.zeros(3), g), [0, 0, -G])
    lean = rotation([0.0, 0.3, 0.0])  # pitched forward: AngleY > 0
    assert accelerometer(lean, np.zeros(3), g)[0] == pytest.approx(G * math.sin(0.3))
    np.testing.assert_allclose(accelerometer(np.eye(3), g, g), 0.0)  # free fall
    assert accelerometer(np.eye(3), np.array([0, 0, 2.0]), g)[2] == pytest.approx(-G - 2.0)


def test_fsrs_share_a_load_by_where_it_presses_and_keep_its_total():
    rect = FSR_RECTANGLES[FOOT_LINKS[0]]
    front, rear, left, right = rect
    centre = [[(front + rear) / 2, (left + right) / 2, -0.045]]
    np.testing.assert_allclose(fsr_split(np.array(centre), np.array([4 * G]), rect), 1.0)
    corners = np.array([[0.1, 0.05, -0.045], [-0.06, -0.04, -0.045]])  # beyond FL and RR
    np.testing.assert_allclose(fsr_split(corners, np.array([G, 2 * G]), rect), [1, 0, 0, 2])
    points = np.random.default_rng(0).uniform([-0.06, -0.04, -0.05], [0.1, 0.05, -0.04], (9, 3))
    forces = np.random.default_rng(1).uniform(-1.0, 20.0, 9)  # a pull is no pressure
    assert fsr_split(points, forces, rect).sum() == pytest.approx(np.maximum(forces, 0).sum() / G)


def test_currents_come_from_the_torque_and_one_motor_drives_both_hip_yaw_pitches():
    motors = thermal.motors(default_settings("mujoco").servo)
    torques = np.zeros(24)
    knee = list(body.SIMULATED).index(body.INDEX["LKneePitch"])
    torques[knee] = -2.0
    torques[thermal.HIP_YAW_PITCH] = [0.3, 0.2]
    amps = thermal.currents(motors, torques, np.array([False, True]))
    # the V3.x page's RE-Max 24 at 21.6 V: k_t = 21.6 / 8000 rpm; knee reduction 130.85
    k_t = thermal.SUPPLY_V / (8000 * 2 * math.pi / 60)
    assert amps[body.INDEX["LKneePitch"]] == pytest.approx(2.0 / (130.85 * 0.7 * k_t))
    hyp = amps[[body.INDEX["LHipYawPitch"], body.INDEX["RHipYawPitch"]]]
    assert hyp[0] == hyp[1] == pytest.approx(0.5 / (201.3 * 0.7 * k_t))
    assert amps[body.INDEX["LHand"]] == 0.0 and amps[body.INDEX["RHand"]] == thermal.HAND_CURRENT_A
    assert amps[body.INDEX["HeadYaw"]] == 0.0


def test_a_hard_load_heats_a_motor_within_seconds_and_rest_cools_it_back():
    motors = thermal.motors(default_settings("mujoco").servo)
    model = thermal.Thermal(motors)
    crouch = np.zeros(24)  # a deep crouch: each knee holds about 1.4 N m (the mock, measured)
    crouch[[list(body.SIMULATED).index(body.INDEX[k]) for k in ("LKneePitch", "RKneePitch")]] = 1.4
    amps = thermal.currents(motors, crouch, np.zeros(2, bool))
    for _ in range(2000):  # 20 s of control ticks
        model.step(amps, 0.01)
    rise = model.temperature - thermal.AMBIENT_C
    assert rise[body.INDEX["LKneePitch"]] >= 1.0
    assert rise[body.INDEX["HeadYaw"]] == 0.0 and rise[body.INDEX["LHand"]] == 0.0
    hot = model.temperature.copy()
    model.step(np.zeros(body.N_BODY), 3600.0)  # an hour at rest, in one exact step
    assert np.all(model.temperature < hot[body.INDEX["LKneePitch"]])
    assert model.temperature[body.INDEX["LKneePitch"]] < thermal.AMBIENT_C + 0.1
    model.step(motors.nominal_a, 3600.0 * 3)  # the rated current held: settles RISE above
    np.testing.assert_allclose(model.temperature, thermal.AMBIENT_C + thermal.RISE_K, rtol=1e-3)


def test_both_engines_give_the_standing_weight_on_the_soles_and_the_servo_torques(engine):
    engine.reset(Scenario())
    for _ in range(100):
        engine.control(STAND_INIT)
    weight = sum(engine.link_masses().values()) * G
    soles = engine.sole_contacts()
    assert set(soles) == set(FOOT_LINKS)
    for points, forces in soles.values():
        assert len(points) == len(forces) >= 3
        np.testing.assert_allclose(points[:, 2], -0.0451, atol=2e-3)  # the sole plane
        assert forces.sum() == pytest.approx(weight / 2, rel=0.1)
    assert sum(f.sum() for _, f in soles.values()) == pytest.approx(weight, rel=0.02)
    torques = engine.joint_torques()
    assert torques.shape == (24,)
    legs = [list(body.SIMULATED).index(body.INDEX[n]) for n in ("LAnklePitch", "RAnklePitch")]
    assert np.all(np.abs(torques[legs]) > 0.1)  # the ankles hold the forward lean


# --- the ALMemory keys over qi ------------------------------------------------------------


@pytest.fixture
def nao(robot, client):
    """ALMotion and ALMemory, on a robot standing at StandInit for half a second."""
    robot.world.reset()
    ticks = robot.world.ticks
    wait_for(lambda: robot.world.ticks > ticks + 50, "half a second of standing", 5.0)
    return client.service("ALMotion"), client.service("ALMemory")


def test_standing_still_the_imu_reads_gravity_and_no_turn(robot, nao):
    _, memory = nao
    ticks = robot.world.ticks  # a reset robot sways for about 1.5 s (0.15 rad/s at first)
    wait_for(lambda: robot.world.ticks > ticks + 100, "the sway to die down", 5.0)
    samples = []
    for _ in range(10):
        samples.append(memory.getListData(GYRO + ACC + ANGLE + OLD_IMU))
        time.sleep(0.02)
    for values in samples:
        gyro, acc, angle, old = values[:3], values[3:6], values[6:9], values[9:]
        assert all(isinstance(v, float) for v in values)
        assert old == gyro + acc  # NAOqi 1.x's names read the same, in SI
        assert max(abs(w) for w in gyro) < 0.05
        assert acc[2] == pytest.approx(-G, abs=0.3)
        # StandInit leans the torso forward a little: gravity shows in +x, as on a NAO
        assert acc[0] == pytest.approx(G * math.sin(angle[1]), abs=0.3)
        assert math.hypot(*acc) == pytest.approx(G, abs=0.3)


def test_standing_both_feet_carry_the_body_weight_about_evenly(robot, nao):
    _, memory = nao
    left, right, contact, weight = (
        *[memory.getListData(keys) for keys in FEET],
        memory.getListData(CONTACT),
        memory.getListData(WEIGHT),
    )
    mass = sum(robot.world.engine.link_masses().values())
    for foot, total in zip((left, right), weight, strict=True):
        assert min(foot) >= 0.0
        assert sum(foot[:4]) == pytest.approx(foot[4], abs=1e-9)  # one snapshot
        assert total == pytest.approx(foot[4], abs=0.05)
        assert 0.4 * mass < total < 0.6 * mass
        assert min(foot[:4]) > 0.1 * total  # each corner carries a share
    assert sum(weight) == pytest.approx(mass, rel=0.05)
    assert contact == [1.0, 1.0, 1.0] and all(isinstance(c, float) for c in contact)


def test_on_one_foot_the_other_loses_contact_and_the_weight_moves(robot, nao):
    motion, memory = nao
    shift = {"LHipRoll": -0.25, "RHipRoll": -0.25, "LAnkleRoll": 0.25, "RAnkleRoll": 0.25}
    motion.angleInterpolation(list(shift), list(shift.values()), [1.0] * 4, True)
    lift = {"RHipPitch": -0.8, "RKneePitch": 1.4, "RAnklePitch": -0.6}
    motion.angleInterpolation(list(lift), list(lift.values()), [0.6] * 3, True)

    def right_foot_up() -> list[float] | None:
        """One snapshot of contacts and weights (separate reads could straddle a graze)."""
        snapshot = memory.getListData([*CONTACT, *WEIGHT])
        return snapshot if snapshot[:3] == [1.0, 0.0, 1.0] else None

    left = wait_for(right_foot_up, "the right foot up", 6.0)[3]
    mass = sum(robot.world.engine.link_masses().values())
    assert left == pytest.approx(mass, rel=0.15)  # the whole robot on the left foot


def test_a_forward_fall_shows_in_the_gyro_sign(nao):
    motion, memory = nao
    motion.angleInterpolation(list(BOW), list(BOW.values()), [3.0] * len(BOW), True, _async=True)
    samples = []
    deadline = time.monotonic() + 5.0
    while not memory.getData("robotHasFallen") and time.monotonic() < deadline:
        samples.append(memory.getListData([*GYRO, ANGLE[1]]))
        time.sleep(0.02)
    assert memory.getData("robotHasFallen"), "the bow did not topple the robot"
    rates = np.array(samples)
    assert rates[:, 1].max() > 0.25  # pitching forward: positive about the torso's y
    assert rates[:, 1].mean() > 0.0 and np.abs(rates[:, 0]).max() < 0.2
    assert rates[-1, 3] - rates[0, 3] > 0.3  # AngleY grew the same way


def test_every_joint_reads_a_temperature_and_a_current(robot, nao):
    motion, memory = nao
    temps = memory.getListData([f"{DEV}/{n}/Temperature/Sensor/Value" for n in BODY_NAMES])
    amps = memory.getListData([f"{DEV}/{n}/ElectricCurrent/Sensor/Value" for n in BODY_NAMES])
    got = dict(zip(BODY_NAMES, zip(temps, amps, strict=True), strict=True))
    assert all(thermal.AMBIENT_C <= t < 90.0 and a >= 0.0 for t, a in got.values())
    assert got["LHand"] == got["RHand"] == (thermal.AMBIENT_C, 0.0)  # still hands
    assert got["LHipYawPitch"] == got["RHipYawPitch"]  # one motor
    assert got["LAnklePitch"][1] > 0.05 > got["HeadYaw"][1]  # standing loads the ankles
    assert got["LAnklePitch"][0] > thermal.AMBIENT_C
    motion.openHand("LHand", _async=True)
    key = f"{DEV}/LHand/ElectricCurrent/Sensor/Value"
    wait_for(
        lambda: memory.getData(key) == thermal.HAND_CURRENT_A, "the moving hand's current", 2.0
    )
