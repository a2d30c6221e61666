"""The mock NAO: NAOqi's conventions, its motion tasks, real time, falls, all through qi.

Most tests talk to one in-process mock robot over a real qi connection on loopback,
exactly as the bridge does; the pure parts (argument parsing, the interpolation, the
task rules) are also tested on their own.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
import qi
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.robot.joints import BODY_NAMES, STAND_INIT, body_posture, posture
from models.task.reality import reality
from runtime.zenoh_cli import free_port
from sims.mock_robot import body, naoqi_args
from sims.mock_robot.body import LOWER, UPPER, joint_indices
from sims.mock_robot.motion import MotionGenerator, pchip_curve
from sims.mock_robot.server import MockRobot
from sims.mock_robot.world import MAX_LAG_S
from tools.doubles.robot_stack import wait_for

FAST = settings(max_examples=50, deadline=None, database=None)
J = body.INDEX
#: StandInit as NAOqi's 26-joint Body (the hands a quarter open).
BODY_STAND_INIT = body_posture("StandInit")
#: A deep bow at the hips: the reality profile's robot falls on its face.
BOW = {"LHipPitch": -1.2, "RHipPitch": -1.2, "LKneePitch": 0.3, "RKneePitch": 0.3}
BOW |= {"LAnklePitch": -0.2, "RAnklePitch": -0.2}


@pytest.fixture
def nao(robot, client):
    """The three services, on a robot standing at StandInit."""
    robot.world.reset()
    return client.service("ALMotion"), client.service("ALMemory"), client.service("ALRobotPosture")


# --- NAOqi's argument conventions ---------------------------------------------------------


def test_names_are_joints_chains_or_lists_of_them():
    assert joint_indices("Body") == list(range(26))
    assert [BODY_NAMES[i] for i in joint_indices("LArm")][-2:] == ["LWristYaw", "LHand"]
    assert joint_indices("LLeg") == [J[n] for n in BODY_NAMES[8:14]]
    assert joint_indices(["HeadYaw", "RArm"]) == [0, *range(20, 26)]
    assert joint_indices(["RHand", "LHand"]) == [25, 7]
    for bad, message in [
        ("Tail", "unknown joint or chain 'Tail'"),
        (["HeadYaw", "Head"], "named twice"),
        ([], "must be a joint"),
        ([3], "is not a string"),
    ]:
        with pytest.raises(InputError, match=message):
            joint_indices(bad)


def test_angle_and_time_lists_follow_naoqi():
    times, angles = naoqi_args.trajectories(0.5, 1.0, 1)  # one joint, one knot
    assert times[0].tolist() == [1.0] and angles[0].tolist() == [0.5]
    times, angles = naoqi_args.trajectories([[0.1, 0.2], 0.3], [[1.0, 2.0], 1.5], 2)
    assert times[1].tolist() == [1.5] and angles[1].tolist() == [0.3]
    times, _ = naoqi_args.trajectories([0.1, 0.2, 0.3], 1.5, 3)  # one time for all joints
    assert [t.tolist() for t in times] == [[1.5]] * 3
    times, _ = naoqi_args.trajectories([[0.1, 0.2], [0.3, 0.4]], [1.0, 2.0], 2)  # shared list
    assert [t.tolist() for t in times] == [[1.0, 2.0]] * 2
    times, _ = naoqi_args.trajectories([0.1, 0.2], [1.0, 2.0], 2)  # a time per joint
    assert [t.tolist() for t in times] == [[1.0], [2.0]]
    for a, t, message in [
        ([0.1, 0.2], [1.0], "2 angles but 1 times"),
        ([0.1], [0.0], "positive and increasing"),
        ([0.1, 0.2], [1.0, 1.0], "positive and increasing"),
        ([[0.1], [0.2]], [[1.0]], "a list per joint"),
        ([float("nan")], [1.0], "expected a number or a non-empty list"),
    ]:
        with pytest.raises(InputError, match=message):
            naoqi_args.trajectories(a, t, 2 if isinstance(a[0], list) else 1)


# --- the interpolation and the task rules ---------------------------------------------------


@given(
    steps=st.lists(
        st.tuples(
            st.integers(20, 1000).map(lambda ms: ms / 1000),
            st.integers(-2000, 2000).map(lambda mrad: mrad / 1000),
        ),
        min_size=1,
        max_size=8,
    ),
    v0=st.integers(-1000, 1000).map(lambda v: v / 1000),
)
@FAST
def test_pchip_passes_every_knot_and_never_overshoots_between_them(steps, v0):
    times = np.cumsum([0.0] + [d for d, _ in steps])
    angles = np.array([0.0] + [a for _, a in steps])
    curve = pchip_curve(times, angles, v0)
    for t, a in zip(times, angles, strict=True):
        assert curve.at(t)[0] == pytest.approx(a, abs=1e-9)
    assert curve.at(0.0)[1] == pytest.approx(v0)
    assert curve.at(times[-1])[1] == 0.0
    for i in range(1, len(times) - 1):  # a joint that turns back stands still there
        if (angles[i] - angles[i - 1]) * (angles[i + 1] - angles[i]) <= 0:
            assert curve.slopes[i] == 0.0
        lo, hi = sorted((angles[i], angles[i + 1]))
        for s in np.linspace(0, 1, 11):
            p = curve.at(times[i] + s * (times[i + 1] - times[i]))[0]
            assert lo - 1e-9 <= p <= hi + 1e-9


def test_a_task_on_booked_joints_waits_for_them_and_times_from_its_start():
    g = MotionGenerator(BODY_STAND_INIT)
    first = g.interpolate([0, 1], [np.array([1.0])] * 2, [np.array([0.5])] * 2, now=0.0)
    second = g.interpolate([0], [np.array([1.0])], [np.array([-0.5])], now=0.1)
    third = g.interpolate([2], [np.array([0.5])], [np.array([1.0])], now=0.1)  # free joint
    assert not g.available([0]) and not g.available([2]) and g.available([3])
    for k in range(1, 101):
        q = g.step(k * 0.01, 0.01)
    assert first.done.is_set() and third.done.is_set() and not second.done.is_set()
    assert q[0] == pytest.approx(0.5), "the second task has not moved the joint yet"
    for k in range(101, 160):
        q = g.step(k * 0.01, 0.01)
    assert -0.5 < q[0] < 0.5 and not second.done.is_set(), "it plays over 1 s from t = 1"
    for k in range(160, 205):
        q = g.step(k * 0.01, 0.01)
    assert second.done.is_set() and q[0] == pytest.approx(-0.5)


def test_set_angles_streams_over_set_angles_and_kills_end_waiting_tasks():
    g = MotionGenerator(BODY_STAND_INIT)
    older = g.set_angles([0], np.array([1.0]), 0.1)
    newer = g.set_angles([0], np.array([-1.0]), 0.1)
    assert older.done.is_set() and not newer.done.is_set(), "the newer target wins"
    waiting = g.interpolate([0], [np.array([1.0])], [np.array([0.0])], now=0.0)
    g.kill_using([0])
    assert newer.done.is_set() and waiting.done.is_set() and g.available([0])
    running = g.interpolate([1], [np.array([1.0])], [np.array([0.3])], now=0.0)
    queued = g.interpolate([1], [np.array([1.0])], [np.array([0.0])], now=0.0)
    assert g.kill_all() == 1 and running.done.is_set() and queued.done.is_set()
    held = g.step(5.0, 0.01)
    assert np.array_equal(held, g.step(6.0, 0.01)), "after killAll every joint holds"


def test_commands_stay_in_the_limits_and_the_hip_yaw_pitches_move_together():
    g = MotionGenerator(BODY_STAND_INIT)
    g.interpolate([J["LKneePitch"]], [np.array([0.5])], [np.array([9.0])], now=0.0)
    g.set_angles([J["LHipYawPitch"], J["HeadYaw"]], np.array([-0.5, -9.0]), 1.0)
    for k in range(200):
        q = g.step(k * 0.01, 0.01)
    assert q[J["LKneePitch"]] == pytest.approx(UPPER[J["LKneePitch"]])
    assert q[J["HeadYaw"]] == pytest.approx(LOWER[J["HeadYaw"]])
    assert q[J["RHipYawPitch"]] == q[J["LHipYawPitch"]] == pytest.approx(-0.5)
    assert not g.busy()


# --- through qi ----------------------------------------------------------------------------


def test_it_stands_at_stand_init_and_answers_like_naoqi(nao):
    motion, memory, posture_service = nao
    q = np.array(motion.getAngles("Body", True))
    assert q.shape == (26,) and np.max(np.abs(q - BODY_STAND_INIT)) < 0.1
    assert motion.getAngles("Body", False) == pytest.approx(BODY_STAND_INIT.tolist())
    assert motion.getAngles(["LHand", "RHand"], True) == pytest.approx([0.25, 0.25])
    assert motion.getStiffnesses("LArm") == [1.0] * 6 and motion.robotIsWakeUp()
    assert posture_service.getPosture() == "StandInit"
    assert "Stand" in posture_service.getPostureList()
    pitch = memory.getData("Device/SubDeviceList/InertialSensor/AngleY/Sensor/Value")
    assert 0.03 < pitch < 0.25, "StandInit leans the torso forward"
    assert memory.getData("robotHasFallen") is False
    assert "LKneePitch" in motion.getSummary()


def test_angle_interpolation_blocks_for_its_time_and_reaches_the_knots(nao, robot):
    motion, _, _ = nao
    t0 = time.monotonic()
    motion.angleInterpolation(
        ["HeadYaw", "HeadPitch"], [[0.5, 0.2], [0.3]], [[0.3, 0.6], [0.6]], True
    )
    took = time.monotonic() - t0
    assert 0.59 < took < 1.5, f"took {took:.3f} s for a 0.6 s trajectory"
    assert motion.getAngles(["HeadYaw", "HeadPitch"], False) == pytest.approx([0.2, 0.3])
    sensed = motion.getAngles(["HeadYaw", "HeadPitch"], True)
    wait_for(
        lambda: np.allclose(
            motion.getAngles(["HeadYaw", "HeadPitch"], True), [0.2, 0.3], atol=0.03
        ),
        f"the head to get there (at {sensed})",
        timeout=2.0,
    )
    motion.angleInterpolation("HeadYaw", -0.2, 0.3, False)  # relative
    assert motion.getAngles("HeadYaw", False) == pytest.approx([0.0], abs=1e-9)


def test_calls_are_answered_during_a_motion_and_kill_all_ends_it_at_once(nao):
    motion, _, _ = nao
    f = motion.angleInterpolation("LShoulderPitch", [0.0], [3.0], True, _async=True)
    t0, calls = time.monotonic(), 0
    while time.monotonic() - t0 < 0.3:
        motion.getAngles("Body", True)
        calls += 1
    t1 = time.monotonic()
    motion.killAll()
    f.wait(2000)
    stopped = time.monotonic() - t1
    print(
        f"\ngetAngles during a motion: {calls / 0.3:.0f}/s; killAll ended it in {stopped * 1000:.1f} ms"
    )
    assert calls > 30 and not f.hasError()
    assert stopped < 0.5
    held = motion.getAngles("LShoulderPitch", False)[0]
    assert 0.0 < held < STAND_INIT[J["LShoulderPitch"]], "it stopped part way"
    time.sleep(0.05)
    assert motion.getAngles("LShoulderPitch", False)[0] == held


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda m: m.angleInterpolation("HeadYaw", [0.1], [-1.0], True), "positive and increasing"),
        (lambda m: m.angleInterpolation("HeadYaw", 0.1, 1.0, "yes"), "isAbsolute"),
        (lambda m: m.setAngles("Body", [0.0] * 3, 0.5), "expected one number or 26"),
        (lambda m: m.setAngles("HeadYaw", 0.3, 1.5), "fractionMaxSpeed"),
        (lambda m: m.angleInterpolationWithSpeed("Head", [0.1, "x"], 0.5), "not a number"),
        (lambda m: m.setStiffnesses("Leg", 0.0), "unknown joint or chain 'Leg'"),
        (lambda m: m.getAngles("Body"), "Arguments types did not match"),
    ],
)
def test_bad_arguments_are_refused_by_name_and_nothing_moves(nao, call, message):
    motion, memory, _ = nao
    before = memory.getData("Dualsim/MotionCommands"), motion.getAngles("Body", False)
    with pytest.raises(RuntimeError, match=message) as refused:
        call(motion)
    assert (memory.getData("Dualsim/MotionCommands"), motion.getAngles("Body", False)) == before
    # as NAOqi answers: the message, no Python traceback and none of the server's paths
    assert "At:" not in str(refused.value) and ".py" not in str(refused.value)


def test_memory_refuses_unknown_keys(nao):
    _, memory, _ = nao
    with pytest.raises(RuntimeError, match="data not found for key 'Foo/Bar'"):
        memory.getListData(["robotHasFallen", "Foo/Bar"])
    assert "Device/SubDeviceList/RKneePitch/Hardness/Actuator/Value" in memory.getDataListName()


def test_stiffness_is_set_and_read_back_clamped(nao):
    motion, memory, _ = nao
    motion.setStiffnesses(["LArm", "HeadYaw"], [0.0] * 6 + [2.0])
    assert motion.getStiffnesses(["LElbowRoll", "HeadYaw", "RElbowRoll"]) == [0.0, 1.0, 1.0]
    assert not motion.robotIsWakeUp()
    key = "Device/SubDeviceList/LElbowRoll/Hardness/Actuator/Value"
    wait_for(lambda: memory.getData(key) == 0.0, "the stiffness to reach ALMemory", 1.0)
    motion.wakeUp()
    assert motion.robotIsWakeUp()


def test_a_fall_is_detected_and_reported_as_naoqi_does(nao):
    motion, memory, posture_service = nao
    names = list(BOW)  # bowing for 3 s, the robot falls after about 1.6 s
    t0 = time.monotonic()
    motion.angleInterpolation(names, list(BOW.values()), [3.0] * len(names), True)
    took = time.monotonic() - t0
    assert memory.getData("robotHasFallen") is True
    assert memory.getData("ALMotion/RobotIsFalling") is True
    assert took < 2.9, "the fall manager ended the motion early"
    assert memory.getData("Dualsim/FallCause")
    assert posture_service.getPosture() in ("LyingBelly", "LyingBack")
    t0 = time.monotonic()
    assert posture_service.goToPosture("StandInit", 0.5) is True  # from the floor: gets up
    assert time.monotonic() - t0 >= 1.0, "it lies still a second before it gets up"
    assert memory.getData("robotHasFallen") is False
    assert posture_service.getPosture() == "StandInit"


def test_go_to_posture_moves_within_the_speed_fraction(nao):
    _, _, posture_service = nao
    t0 = time.monotonic()
    assert posture_service.goToPosture("Stand", 0.2) is True
    took = time.monotonic() - t0
    assert took > 0.1
    assert posture_service.getPosture() in ("Stand", "StandInit")
    with pytest.raises(RuntimeError, match="unknown posture 'Sitting'"):
        posture_service.goToPosture("Sitting", 0.5)
    # a NAOqi posture the mock has no joint values for: not reached, as a NAO answers
    assert posture_service.goToPosture("Sit", 0.5) is False
    assert np.max(np.abs(posture("Stand") - STAND_INIT)) > 0.1


def test_a_reset_is_done_only_once_the_robot_reads_stand_init(nao, robot):
    """The snapshot the services read is the reset robot's from the moment reset returns
    (it used to be the one before the reset for a tick)."""
    motion, memory, posture_service = nao
    stand_init = body_posture("StandInit")
    knee = BODY_NAMES.index("LKneePitch")
    for _ in range(3):
        assert posture_service.goToPosture("Crouch", 1.0) is True
        robot.world.reset()
        read = memory.getData("Device/SubDeviceList/LKneePitch/Position/Sensor/Value")
        assert abs(read - stand_init[knee]) < 0.05
        assert np.max(np.abs(np.array(motion.getAngles("Body", True)) - stand_init)) < 0.05


def test_the_world_keeps_real_time_or_says_it_fell_behind(robot):
    """Over 1-s windows the loop never runs ahead of the wall clock, and it never falls
    behind silently: a window short of 100 Hz by more than the allowed lag counts an
    overrun. (How close to 100 Hz it runs on a loaded machine is a benchmark figure:
    ``dualsim-lab bench robot``.)"""
    w, lag_ticks = robot.world, MAX_LAG_S / robot.world.dt
    for _ in range(3):
        ticks, overruns, t0 = w.ticks, w.overruns, time.monotonic()
        time.sleep(1.0)
        ran, elapsed = w.ticks - ticks, time.monotonic() - t0
        expected = elapsed / w.dt
        print(f"\nmock robot: {ran} ticks in {elapsed:.3f} s, {w.overruns - overruns} overruns")
        assert ran <= expected + 2, "ran ahead of real time"
        assert ran >= expected - lag_ticks - 2 or w.overruns > overruns, "fell behind silently"


@pytest.mark.world
def test_the_pybullet_reality_serves_too():
    with MockRobot(reality("new-robot-on-grippy-carpet"), "tcp://127.0.0.1:0") as r:
        s = qi.Session()
        s.connect(r.url)
        try:
            memory = s.service("ALMemory")
            assert memory.getData("Dualsim/Engine") == "bullet"
            wait_for(lambda: r.world.ticks > 50, "half a second of physics", 5.0)
            assert s.service("ALRobotPosture").getPosture() == "StandInit"
        finally:
            s.close()


@pytest.mark.world
def test_the_command_serves_naoqi_and_refuses_bad_options(tmp_path):
    url = f"tcp://127.0.0.1:{free_port()}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sims.mock_robot.cli", "--naoqi", url],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        s = qi.Session()

        def up() -> bool:
            try:
                if not s.isConnected():
                    s.connect(url)
                return s.service("ALRobotPosture").getPosture() == "StandInit"
            except RuntimeError:  # not listening yet, or its services not registered yet
                return False

        wait_for(up, "the mock robot command to serve")
        s.close()
    finally:
        proc.terminate()
        assert proc.wait(10) == 0
    bad = tmp_path / "bad.json"
    bad.write_text('{"friction": -1}')
    for args, message in [
        (["--scenario", str(bad)], "scenario friction"),
        (["--joint-noise", "2"], "--joint-noise must be in"),
        (["--naoqi", "tcp://256.1.1.1:1"], "cannot listen"),
    ]:
        done = subprocess.run(
            [sys.executable, "-m", "sims.mock_robot.cli", *args], capture_output=True, text=True
        )
        assert done.returncode == 2 and message in done.stderr


def test_a_naoqi_users_start_up_script_runs_unchanged(nao, client):
    """The first lines of many NAO scripts (Choregraphe exports, lab init scripts): life
    off, breathing and idle posture off, protections and smart stiffness switched, the
    motion config set; each read back as set; walking says plainly it is not there."""
    motion, _, posture_service = nao
    life = client.service("ALAutonomousLife")
    life.setState("disabled")
    assert life.getState() == "disabled"
    with pytest.raises(RuntimeError, match="'asleep' is not one of") as refused:
        life.setState("asleep")
    assert "At:" not in str(refused.value)
    motion.setBreathEnabled("Body", False)
    motion.setIdlePostureEnabled("Arms", 0)  # NAOqi takes an int for a bool
    motion.setExternalCollisionProtectionEnabled("All", False)
    motion.setSmartStiffnessEnabled(True)
    motion.setMotionConfig([["SMART_STIFFNESS_ENABLED", True]])
    assert motion.getBreathEnabled("Body") is False
    assert motion.getIdlePostureEnabled("Arms") is False
    assert motion.getExternalCollisionProtectionEnabled("All") is False
    assert motion.getSmartStiffnessEnabled() is True
    motion.wakeUp()
    assert posture_service.goToPosture("StandInit", 0.5) is True
    motion.angleInterpolation(["HeadYaw", "HeadPitch"], [0.2, -0.1], 0.5, True)  # one time
    assert motion.getAngles("HeadYaw", True)[0] == pytest.approx(0.2, abs=0.05)
    with pytest.raises(RuntimeError, match="walking is not supported by the mock robot"):
        motion.moveTo(0.2, 0.0, 0.0)
    assert motion.moveIsActive() is False
    with pytest.raises(RuntimeError, match="must be true or false"):
        motion.setBreathEnabled("Body", "no")


# --- NAOqi's 26-joint Body and the rest of ALMotion ------------------------------------------


def test_the_body_is_naoqis_26_joints_with_the_hands(nao):
    motion, _, _ = nao
    names = motion.getBodyNames("Body")
    assert names == list(BODY_NAMES) and len(names) == 26
    assert names[7] == "LHand" and names[-1] == "RHand"
    assert motion.getJointNames("RArm")[-1] == "RHand"
    limits = motion.getLimits("LHand")
    assert limits == [[0.0, 1.0, pytest.approx(8.33), pytest.approx(0.292)]]
    knee = motion.getLimits("LKneePitch")[0]
    assert knee[0] < 0 < 2.0 < knee[1] and knee[2] > 5
    keys, values = motion.getRobotConfig()
    assert dict(zip(keys, values, strict=True))["Model Type"] == "naoH25"
    motion.setAngles("Body", BODY_STAND_INIT.tolist(), 0.5)  # 26 values, as on a NAO
    motion.setStiffnesses("Body", [1.0] * 26)


def test_hands_open_and_close_and_read_back_like_joints(nao):
    motion, _, _ = nao
    t0 = time.monotonic()
    motion.openHand("LHand")
    took = time.monotonic() - t0
    assert motion.getAngles("LHand", True) == pytest.approx([1.0], abs=1e-3)
    assert 0.05 < took < 1.0, f"opening took {took:.3f} s"
    motion.closeHand("RHand")
    assert motion.getAngles(["LHand", "RHand"], True) == pytest.approx([1.0, 0.0], abs=1e-3)
    motion.angleInterpolation("RHand", 0.6, 0.5, True)
    assert motion.getAngles("RHand", True) == pytest.approx([0.6], abs=0.02)
    motion.setStiffnesses("LHand", 0.0)
    motion.closeHand("LHand")  # a limp hand does not move
    assert motion.getAngles("LHand", True) == pytest.approx([1.0], abs=1e-3)
    with pytest.raises(RuntimeError, match="handName must be 'LHand' or 'RHand'"):
        motion.openHand("LArm")


def test_change_angles_moves_relative_to_the_command_without_blocking(nao):
    motion, _, _ = nao
    before = motion.getAngles("HeadYaw", False)[0]
    t0 = time.monotonic()
    motion.changeAngles("HeadYaw", 0.3, 0.2)
    assert time.monotonic() - t0 < 0.1, "changeAngles does not block"
    wait_for(
        lambda: motion.getAngles("HeadYaw", False)[0] == pytest.approx(before + 0.3),
        "the head to turn by 0.3 rad",
        timeout=3.0,
    )


def test_stiffness_interpolation_ramps_and_blocks_for_its_time(nao):
    motion, _, _ = nao
    motion.setStiffnesses("RArm", 1.0)
    call = motion.stiffnessInterpolation("RArm", 0.0, 0.6, _async=True)
    time.sleep(0.3)
    half = motion.getStiffnesses("RElbowRoll")[0]
    call.wait(3000)
    assert not call.hasError()
    assert 0.2 < half < 0.8, f"half way it was {half}"
    assert motion.getStiffnesses("RArm") == [0.0] * 6
    with pytest.raises(RuntimeError, match=r"in \[0, 1\]"):
        motion.stiffnessInterpolation("Head", 1.5, 1.0)
    motion.wakeUp()


def test_a_choregraphe_bezier_timeline_passes_its_keys_at_their_times(nao):
    motion, _, _ = nao
    names = ["HeadYaw", "HeadPitch"]
    times = [[0.4, 0.8], [0.8]]
    keys = [
        [[0.4, [3, -0.13, 0.0], [3, 0.13, 0.0]], [-0.2, [3, -0.13, 0.0], [3, 0.0, 0.0]]],
        [[0.25, [3, -0.27, 0.0], [3, 0.0, 0.0]]],
    ]
    t0 = time.monotonic()
    call = motion.angleInterpolationBezier(names, times, keys, _async=True)
    seen = []
    while not call.isFinished():
        seen.append((time.monotonic() - t0, motion.getAngles("HeadYaw", False)[0]))
        time.sleep(0.01)
    assert not call.hasError(), call.error() if call.hasError() else ""
    near_first_key = [a for t, a in seen if 0.35 < t < 0.45]
    assert max(near_first_key) == pytest.approx(0.4, abs=0.03)
    assert motion.getAngles(names, False) == pytest.approx([-0.2, 0.25])
    with pytest.raises(RuntimeError, match=r"a handle must be \[type, dt, da\]"):
        motion.angleInterpolationBezier(["HeadYaw"], [[1.0]], [[[0.1, [3], [3, 0, 0]]]])


def test_an_int_is_taken_for_a_bool_as_naoqi_takes_it(nao):
    motion, _, _ = nao
    motion.angleInterpolation("HeadYaw", 0.2, 0.2, 1)  # isAbsolute = 1
    motion.angleInterpolation("HeadYaw", 0.1, 0.2, 0)  # relative
    assert motion.getAngles("HeadYaw", False) == pytest.approx([0.3])
    motion.setFallManagerEnabled(1)
    assert motion.getFallManagerEnabled() is True


def test_rhipyawpitch_follows_its_twin_and_the_queue_is_first_come_first_served():
    g = MotionGenerator(BODY_STAND_INIT)
    alone = g.set_angles([J["RHipYawPitch"]], np.array([0.3]), 1.0)
    assert alone.done.is_set() and g.available([J["RHipYawPitch"]]), "a NAO ignores it"
    holder = g.interpolate([2], [np.array([1.0])], [np.array([0.5])], now=0.0)
    first = g.interpolate([1, 2], [np.array([0.5])] * 2, [np.array([0.1])] * 2, now=0.0)
    later = g.interpolate([1], [np.array([0.5])], [np.array([0.2])], now=0.0)
    g.step(0.5, 0.01)
    assert g.available([1]) and not first.done.is_set()
    assert not later.done.is_set(), "joint 1 is free, but the older task waits for it first"
    g.step(0.51, 0.01)
    assert g.commands()[1] == pytest.approx(BODY_STAND_INIT[1]), "and nothing has moved it"
    for k in range(51, 260):
        g.step(k * 0.01, 0.01)
    assert holder.done.is_set() and first.done.is_set() and later.done.is_set()


def test_a_stopped_posture_move_is_not_reached_and_a_stopped_rest_stays_stiff(nao):
    motion, _, posture_service = nao
    going = posture_service.goToPosture("Crouch", 0.1, _async=True)
    time.sleep(0.3)
    motion.killAll()
    assert going.value(3000) is False
    resting = motion.rest(_async=True)
    time.sleep(0.3)
    posture_service.stopMove()
    resting.wait(3000)
    assert motion.robotIsWakeUp(), "a rest stopped part way does not drop the robot"
    with pytest.raises(RuntimeError, match="unknown joint or chain 'Nope'") as refused:
        motion.getLimits("Nope")
    assert ".py" not in str(refused.value)
