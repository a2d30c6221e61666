"""The bridge end to end: a real ``dualsim-bridge`` process, real Zenoh on loopback, and a
mock robot behind real qi, whose physics this test process reads as ground truth.

"Nothing moves" is checked on the robot itself: the mock counts every motion command
it receives (ALMemory ``Dualsim/MotionCommands``) and its joint commands must not
change. Timings are measured on the robot's ground truth and printed; the asserts on
them are generous bounds, the benchmark reports medians.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.gate.tickets import load_or_create_key
from models.motion.keyframes import Motion, sample_kick
from models.motion.timeline import Timeline
from models.robot.joints import JOINT_NAMES, LOWER, STAND_INIT, UPPER
from models.wire.keys import (
    ROBOT_ESTOP,
    ROBOT_EXECUTE,
    ROBOT_HEARTBEAT,
    ROBOT_OUTCOME,
    ROBOT_OUTCOME_ACK,
    ROBOT_POSTURE,
    ROBOT_RESET,
    ROBOT_STATE,
)
from models.wire.posture import PostureDone, PostureRequest
from models.wire.robot_protocol import Accepted, EstopAck, ExecuteRequest, Outcome, Refused
from nao_bridge.execution import Execution
from nao_bridge.naoqi import Credentials, LinkDown, NaoqiLink
from nao_bridge.safety import Refusal, check_speed, check_velocity, clamp, tilt_deg
from nao_bridge.stopper import Stopper
from tools.doubles.motions import arm_swing
from tools.doubles.robot_stack import RobotStack, wait_for
from tools.doubles.stop_timing import stop_timing

J = {n: i for i, n in enumerate(JOINT_NAMES)}
#: The tickets play 1 s of motion time (so 2 s at speed 0.5) and watch 0.2 s after.
PLAYBACK = {"episode_s": 1.0, "settle_s": 0.2}


def bow() -> Motion:
    """A deep bow at the hips: the mock robot falls on its face."""
    k = STAND_INIT.copy()
    for side in "LR":
        k[J[f"{side}HipPitch"]], k[J[f"{side}KneePitch"]], k[J[f"{side}AnklePitch"]] = (
            -1.2,
            0.3,
            -0.2,
        )
    return Motion(np.array([k] * 4), np.full(4, 0.4))


def fast_kick() -> Motion:
    """The sample kick ten times faster: too fast for the NAO at speed 0.5."""
    m = sample_kick()
    return Motion(m.keyframes, m.durations / 10)


# --- the safety rules on their own ---------------------------------------------------------


def test_speed_above_the_maximum_is_refused():
    check_speed(0.5, 0.5)
    with pytest.raises(Refusal, match="speed 0.6 is above this bridge's maximum of 0.5"):
        check_speed(0.6, 0.5)


def test_a_joint_too_fast_at_the_requested_speed_is_refused_by_name():
    check_velocity(Timeline(sample_kick(), 1.0), 1.0)
    with pytest.raises(Refusal, match=r"RHipPitch would reach \d+\.\d+ rad/s at speed 0.5") as e:
        check_velocity(Timeline(fast_kick(), 0.5), 1.0)
    assert e.value.code == "velocity"
    with pytest.raises(Refusal, match="0.3 of the NAO's limit"):
        check_velocity(Timeline(sample_kick(), 1.0), 0.3)


def test_clamp_keeps_the_limits_and_the_hip_motor_coupling():
    high, low = clamp(np.full(24, 9.0)), clamp(np.full(24, -9.0))
    assert (
        high[J["LKneePitch"]] == UPPER[J["LKneePitch"]] and low[J["HeadYaw"]] == LOWER[J["HeadYaw"]]
    )
    assert high[J["RHipYawPitch"]] == high[J["LHipYawPitch"]] == UPPER[J["LHipYawPitch"]]


def test_tilt_comes_from_both_imu_angles():
    assert tilt_deg(0.0, 0.0) == 0.0
    assert tilt_deg(0.0, np.radians(30)) == pytest.approx(30)
    assert tilt_deg(np.radians(60), np.radians(60)) == pytest.approx(np.degrees(np.arccos(0.25)))


def test_the_summary_compares_the_timeline_with_the_measurements():
    tl = Timeline(sample_kick(), 0.5)
    ex = Execution("e", "r", "c", "h", "mock", 0.5, tl, duration_s=2.0, t0=100.0)
    amps = np.zeros(24)
    amps[3] = 2.0
    for i in range(201):
        t = i * 0.01
        ex.record(100.0 + t, clamp(tl.sample([t]))[0] + 0.01, 5.0 + t, np.full(24, 30 + t), amps)
    # After the end only the tilt, the heat and the current count.
    ex.record(103.0, STAND_INIT, 40.0, np.full(24, 35.0), np.zeros(24))
    s = ex.summary(with_trajectory=True)
    assert s.samples == 201 and s.duration_s == pytest.approx(2.0)
    assert s.rms_error == pytest.approx(0.01) and s.max_error == pytest.approx(0.01)
    assert s.max_tilt_deg == 40.0 and len(s.joint_rms) == 24
    assert s.peak_temperature == [35.0] * 24 and s.peak_current == amps.tolist()
    assert s.joint_load[3] == pytest.approx(4.0) and sum(s.joint_load) == pytest.approx(4.0)
    assert 19 <= len(s.trajectory.t) <= 22, "decimated to about 10 Hz"
    ex.finish("fell", "tilt")
    assert (ex.outcome(final=False).state, ex.outcome(final=False).reason) == ("running", "")
    assert (ex.outcome(final=True).state, ex.outcome(final=True).reason) == ("fell", "tilt")
    assert ex.outcome(final=False).summary.trajectory is None


# --- the whole stack -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    # Falls persist across tests (the bridge's hourly limit): the module's tests may fall in
    # any number and order; the limit has a test of its own, on a stack of its own.
    args = ("--max-falls-per-hour", "1000")
    with RobotStack(tmp_path_factory.mktemp("bridge"), bridge_args=args, **PLAYBACK) as s:
        yield s


@pytest.fixture
def robot(stack):
    """The stack with the robot back at StandInit and the dead-man held."""
    stack.heartbeats(True)
    stack.reset_robot()
    return stack


def still(stack: RobotStack):
    """What must not change if nothing moved the robot."""
    return stack.motion_commands(), stack.commanded().tolist()


def test_state_is_published_at_over_50_hz_with_the_robot_in_it(robot):
    """The rate is taken over 1-s windows, up to five: the machine is shared, and one
    window at the rate shows the bridge sustains it (the benchmark reports the median)."""
    rates = []
    while len(rates) < 5 and not (rates and rates[-1] >= 50):
        t0 = time.monotonic()
        time.sleep(1.0)
        rates.append(sum(1 for t in robot.state_times if t > t0) / (time.monotonic() - t0))
    print(f"\nstate rate: {', '.join(f'{r:.0f}' for r in rates)} Hz")
    assert rates[-1] >= 50
    s = robot.state
    assert s.connected and not s.busy and not s.fallen and s.target == "mock"
    assert np.max(np.abs(np.array(s.joints) - STAND_INIT)) < 0.1
    assert s.stiffness == [1.0] * 24 and 0 < s.tilt < 15 and s.heartbeat_age < 0.5


def _requests(stack: RobotStack) -> list[tuple[str, bytes, str, str]]:
    m = sample_kick()
    good = stack.ticket(m, 0.5)
    tampered = replace(good, candidate="someone-else")
    altered = Motion(m.keyframes, m.durations * 1.01)
    unticketed = msgpack.unpackb(ExecuteRequest(m, good, "mock", 0.5).encode())
    del unticketed["ticket"]
    taken_back = stack.ticket(m, 0.5)
    stack.revoke(taken_back, "the operator rejected cand-1")
    return [
        ("unticketed", msgpack.packb(unticketed), "malformed", "missing field 'ticket'"),
        ("tampered", ExecuteRequest(m, tampered, "mock", 0.5).encode(), "ticket", "does not verify"),
        ("other motion", ExecuteRequest(altered, good, "mock", 0.5).encode(), "ticket", "another motion"),
        ("expired", ExecuteRequest(m, stack.ticket(m, 0.5, ttl_s=-1), "mock", 0.5).encode(), "ticket", "expired"),
        ("other key", ExecuteRequest(m, replace(good, signature="0" * 64), "mock", 0.5).encode(), "ticket", "does not verify"),
        ("for the nao", ExecuteRequest(m, stack.ticket(m, 0.5, target="nao"), "mock", 0.5).encode(), "ticket", "target 'nao'"),
        ("wrong target", ExecuteRequest(m, good, "nao", 0.5).encode(), "target", "drives the 'mock' robot"),
        ("other robot", ExecuteRequest(m, stack.ticket(m, 0.5, robot="nao-7"), "mock", 0.5).encode(), "ticket", "for robot 'nao-7'"),
        ("other speed", ExecuteRequest(m, good, "mock", 0.4).encode(), "ticket", "for speed 0.5, not 0.4"),
        ("taken back", ExecuteRequest(m, taken_back, "mock", 0.5).encode(), "ticket", "says: the operator rejected"),
        ("no evolver", ExecuteRequest(m, stack.ticket(m, 0.5, run="gone"), "mock", 0.5).encode(), "ticket", "did not confirm"),
        ("too long", ExecuteRequest(m, stack.ticket(m, 0.5, episode_s=6.0), "mock", 0.5).encode(), "ticket", "--max-episode of 5"),
        ("too fast", ExecuteRequest(m, stack.ticket(m, 0.8), "mock", 0.8).encode(), "speed", "maximum of 0.5"),
        ("joint too fast", ExecuteRequest(fast_kick(), stack.ticket(fast_kick(), 0.5), "mock", 0.5).encode(), "velocity", "RHipPitch would reach"),
        ("garbage", b"\x00\xff garbage", "malformed", "not MessagePack"),
        ("empty", b"", "malformed", "not MessagePack"),
    ]  # fmt: skip


def test_every_bad_request_is_refused_with_its_reason_and_nothing_moves(robot):
    before = still(robot)
    for name, payload, code, reason in _requests(robot):
        reply = robot.execute_raw(payload)
        assert isinstance(reply, Refused), name
        assert (reply.code, reason in reply.reason) == (code, True), f"{name}: {reply}"
    assert still(robot) == before
    assert not robot.state.busy


def test_without_the_dead_man_nothing_executes(robot):
    robot.heartbeats(False)
    robot.wait_state(lambda s: s.heartbeat_age > 1.0, "the heartbeat to age")
    before = still(robot)
    reply = robot.execute(sample_kick(), 0.5)
    assert isinstance(reply, Refused) and reply.code == "heartbeat"
    assert still(robot) == before


def test_a_valid_ticket_plays_the_motion_at_the_requested_speed(robot):
    m = arm_swing()
    commands = robot.motion_commands()
    t0 = time.monotonic()
    reply = robot.execute(m, 0.5)
    assert isinstance(reply, Accepted) and reply.duration_s == pytest.approx(2.0)
    robot.wait_running(reply.execution)
    outcome = robot.final_outcome(reply.execution)
    took = time.monotonic() - t0
    s = outcome.summary
    print(
        f"\nplayed {s.duration_s:.2f} s in {took:.2f} s; RMS tracking error {s.rms_error:.4f} rad"
    )
    assert outcome.state == "transferred", outcome.reason
    assert (outcome.reason, outcome.progress) == ("", 1.0)
    assert outcome.candidate == "cand-1"
    assert outcome.motion_hash == m.content_hash() and outcome.speed == 0.5
    assert 2.2 <= took < 4.0 and 1.7 < s.duration_s <= 2.03
    assert s.samples >= 100 and s.rms_error < 0.1 and s.max_tilt_deg < 20
    assert robot.motion_commands() - commands >= 5, "fed in chunks"
    running = [o for o in robot.outcomes[reply.execution] if o.state == "running"]
    assert running and all(o.summary.trajectory is None for o in running)
    # The timing: the measured path fits the timeline at speed 0.5, not at 0.4 or 0.6.
    tr = s.trajectory
    fit = {
        speed: float(
            np.sqrt(np.mean((np.array(tr.measured) - Timeline(m, speed).sample(tr.t)) ** 2))
        )
        for speed in (0.4, 0.5, 0.6)
    }
    assert fit[0.5] < 0.8 * min(fit[0.4], fit[0.6]), fit


def test_a_used_ticket_is_refused_even_by_a_restarted_bridge(robot):
    m = sample_kick()
    ticket = robot.ticket(m, 0.5)
    first = robot.execute(m, 0.5, ticket=ticket)
    assert isinstance(first, Accepted)
    robot.estop()
    robot.final_outcome(first.execution)
    robot.reset_robot()
    before = still(robot)
    second = robot.execute(m, 0.5, ticket=ticket)
    assert isinstance(second, Refused) and second.reason == "ticket was already used"
    assert still(robot) == before
    assert (robot.workdir / "mock1.nonces.json").exists()


def test_e_stop_stops_the_motion_at_once(robot):
    reply = robot.execute(arm_swing(), 0.5)
    world = robot.mock.world
    wait_for(lambda: world.fastest_joint() > 0.5, "the robot to move fast", 5.0)
    sent = time.monotonic()
    robot.estop("test")
    outcome = robot.final_outcome(reply.execution)
    assert outcome.state == "aborted" and outcome.reason == "e-stop: harness: test"
    assert 0 < outcome.progress < 1
    time.sleep(0.5)
    timing = stop_timing(world, sent)
    print(
        f"\ne-stop at {timing.speed_before:.2f} rad/s: killAll after {timing.kill_ms:.1f} ms, "
        f"standstill after {timing.standstill_ms:.0f} ms"
    )
    assert timing.kill_ms < 100 and timing.standstill_ms < 500
    held = robot.commanded()
    time.sleep(0.3)
    assert np.array_equal(robot.commanded(), held), "nothing moves after the stop"


def test_e_stop_as_a_query_is_acknowledged_and_garbage_stops_too(robot):
    ok, payload = robot.ask(ROBOT_ESTOP.build(robot=robot.robot), b"")
    assert ok and EstopAck.decode(payload) == EstopAck("mock1", False, "")
    assert robot.reset_estop().was == "malformed e-stop message", "an empty e-stop latches too"
    reply = robot.execute(sample_kick(), 0.5)
    robot.wait_running(reply.execution)
    ok, payload = robot.ask(ROBOT_ESTOP.build(robot=robot.robot), b"\x93garbage")
    assert ok and EstopAck.decode(payload) == EstopAck("mock1", True, reply.execution)
    assert robot.final_outcome(reply.execution).reason == "e-stop: malformed e-stop message"


def test_a_lost_heartbeat_aborts_the_execution(robot):
    reply = robot.execute(sample_kick(), 0.5)
    robot.wait_running(reply.execution)
    robot.heartbeats(False)
    let_go = time.monotonic()
    outcome = robot.final_outcome(reply.execution)
    noticed = time.monotonic() - let_go
    print(f"\ndead-man: aborted {noticed:.2f} s after the last heartbeat (timeout 1 s)")
    assert outcome.state == "aborted" and "operator heartbeat lost" in outcome.reason
    assert 0.8 < noticed < 2.5
    held = robot.commanded()
    time.sleep(0.2)
    assert np.array_equal(robot.commanded(), held)


def test_a_fall_is_reported_and_the_fallen_robot_refuses_work(robot):
    reply = robot.execute(bow(), 0.5)
    outcome = robot.final_outcome(reply.execution)
    assert outcome.state == "fell" and "the robot fell" in outcome.reason
    robot.wait_state(lambda s: s.fallen, "the state to show the fall")
    refused = robot.execute(sample_kick(), 0.5)
    assert isinstance(refused, Refused) and refused.code == "robot" and "down" in refused.reason


def test_a_fallen_robot_stands_up_on_one_posture_command_and_runs_the_next_motion(robot):
    reply = robot.execute(bow(), 0.5)
    assert robot.final_outcome(reply.execution).state == "fell"
    robot.wait_state(lambda s: s.fallen, "the state to show the fall")
    done = robot.posture(PostureRequest("posture", "StandInit", 0.3, "tester"))
    assert isinstance(done, PostureDone), done
    assert (done.reached, done.now, done.command) == (True, "StandInit", "posture")
    robot.wait_state(lambda s: not s.fallen and s.tilt < 15, "the robot back up")
    again = robot.execute(sample_kick(), 0.5)
    assert isinstance(again, Accepted), again
    assert robot.final_outcome(again.execution).state == "transferred"


def test_posture_commands_need_the_dead_man_a_free_robot_and_a_gentle_speed(robot):
    before = still(robot)
    fast = robot.posture(PostureRequest("posture", "Crouch", 0.9))
    assert (
        isinstance(fast, Refused)
        and fast.code == "speed"
        and "above the bridge's 0.5" in (fast.reason)
    )
    ok, raw = robot.ask(ROBOT_POSTURE.build(robot=robot.robot), b"\x93garbage")
    assert not ok and Refused.decode(raw).code == "malformed"
    unknown = msgpack.packb({"v": 1, "kind": "posture_request", "command": "dance"})
    ok, raw = robot.ask(ROBOT_POSTURE.build(robot=robot.robot), unknown)
    assert not ok and "posture.command: 'dance'" in Refused.decode(raw).reason
    assert still(robot) == before
    # during an execution
    running = robot.execute(sample_kick(), 0.5)
    robot.wait_running(running.execution)
    busy = robot.posture(PostureRequest("posture", "Crouch", 0.3))
    assert isinstance(busy, Refused) and busy.code == "busy" and running.execution in busy.reason
    assert robot.final_outcome(running.execution).state == "transferred"
    # during a posture command, an execution is refused
    slow = threading.Thread(target=robot.posture, args=(PostureRequest("posture", "Crouch", 0.05),))
    n = robot.motion_commands()
    slow.start()
    robot.wait(lambda: robot.motion_commands() > n, "the posture move to start")
    refused = robot.execute(sample_kick(), 0.5)
    assert isinstance(refused, Refused) and refused.code == "busy" and "posture" in refused.reason
    slow.join(60)
    # without an operator holding the dead-man
    robot.heartbeats(False)
    robot.wait_state(lambda s: s.heartbeat_age > 1.0, "the heartbeat to age")
    moved = robot.motion_commands()
    alone = robot.posture(PostureRequest("wake"))
    assert isinstance(alone, Refused) and alone.code == "heartbeat"
    assert robot.motion_commands() == moved


def test_letting_go_of_the_dead_man_stops_a_posture_move_part_way(robot):
    replies: list = []
    slow = threading.Thread(
        target=lambda: replies.append(robot.posture(PostureRequest("posture", "Crouch", 0.05)))
    )
    n = robot.motion_commands()
    slow.start()
    robot.wait(lambda: robot.motion_commands() > n, "the posture move to start")
    time.sleep(0.3)
    robot.heartbeats(False)
    slow.join(30)
    try:
        (stopped,) = replies
        assert isinstance(stopped, Refused) and stopped.code == "heartbeat", stopped
        assert "stopped part way" in stopped.reason
        held = robot.commanded()
        time.sleep(0.2)
        assert np.array_equal(robot.commanded(), held), "the robot holds where it stopped"
        assert robot.naoqi("ALRobotPosture").getPosture() != "Crouch"
    finally:
        robot.heartbeats(True)
        robot.wait_state(lambda s: 0 <= s.heartbeat_age < 0.5, "the heartbeat back")


def test_a_robot_away_from_stand_init_is_brought_there_first(robot):
    robot.naoqi("ALMotion").angleInterpolation(
        ["HeadYaw", "LShoulderPitch"], [0.8, 0.5], [0.3, 0.3], True
    )
    reply = robot.execute(sample_kick(), 0.5)
    outcome = robot.final_outcome(reply.execution)
    assert outcome.state == "transferred" and outcome.summary.rms_error < 0.03
    first = np.array(outcome.summary.trajectory.measured[0])
    assert np.max(np.abs(first - STAND_INIT)) < 0.1, "the motion began at StandInit"


def test_an_e_stop_during_the_lead_in_stops_it_and_the_next_e_stop_is_acknowledged(robot):
    robot.naoqi("ALMotion").angleInterpolation(
        ["HeadYaw", "LShoulderPitch"], [1.2, -0.8], [0.5, 0.5], True
    )
    reply = robot.execute(sample_kick(), 0.5)  # a slow lead-in to StandInit first
    time.sleep(0.3)
    robot.estop("during the lead-in")
    assert robot.final_outcome(reply.execution).state == "aborted"
    held = robot.commanded()
    time.sleep(0.3)
    assert np.array_equal(robot.commanded(), held), "the lead-in (goToPosture) was stopped"
    ok, ack = robot.ask(ROBOT_ESTOP.build(robot=robot.robot), b"")
    assert ok and EstopAck.decode(ack).robot == robot.robot, "the stopper still answers"


def test_the_stopper_outlives_a_stop_that_fails():
    class Broken:
        def halt(self, relax: bool) -> None:
            raise AttributeError("no such NAOqi method")

    stopper = Stopper(Broken())  # type: ignore[arg-type]
    stopper.start()
    acked = []
    try:
        for n in range(2):
            stopper.request(False, lambda n=n: acked.append(n))
        assert stopper.wait_idle(5) and acked == [0, 1]
    finally:
        stopper.close()


def test_outcomes_are_answered_to_late_queries(robot):
    """Two executions of its own: what ran before in this module depends on the order."""
    executions = []
    for _ in range(2):
        robot.heartbeats(True)
        robot.reset_robot()
        reply = robot.execute(sample_kick(), 0.5)
        robot.estop()
        robot.final_outcome(reply.execution)
        executions.append(reply.execution)
    key = ROBOT_OUTCOME.build(robot=robot.robot, execution=executions[-1])
    replies = list(robot.session.get(key, timeout=5))
    assert len(replies) == 1 and Outcome.decode(replies[0].ok.payload.to_bytes()).state == "aborted"
    everything = list(robot.session.get(ROBOT_OUTCOME.wildcard(robot=robot.robot), timeout=5))
    answered = {str(r.ok.key_expr).rsplit("/", 1)[-1] for r in everything}
    assert set(executions) <= answered


fuzz = st.one_of(
    st.binary(max_size=64),
    st.builds(lambda d: msgpack.packb({"v": 1, **d}), st.dictionaries(st.sampled_from(["kind", "motion", "ticket", "target", "speed", "operator", "seq", "reason"]), st.one_of(st.none(), st.integers(-5, 5), st.floats(), st.text(max_size=8), st.lists(st.integers(-9, 9), max_size=3)), max_size=6)),
    st.sampled_from([b"", msgpack.packb(None), msgpack.packb({"v": 1, "kind": "execute", "speed": 1e308, "target": "mock", "motion": {}, "ticket": {}})]),
)  # fmt: skip


@pytest.mark.world
@given(payloads=st.lists(fuzz, min_size=5, max_size=5))
@settings(max_examples=12, deadline=None, database=None)
def test_fuzz_on_every_key_gets_answers_and_never_moves_the_robot(stack, payloads):
    stack.heartbeats(True)
    before = still(stack)
    name = {"robot": stack.robot}
    for payload in payloads:
        reply = stack.execute_raw(payload)
        assert isinstance(reply, Refused) and reply.code == "malformed"
        ok, ack = stack.ask(ROBOT_ESTOP.build(**name), payload)
        assert ok and not EstopAck.decode(ack).stopped
        ok, raw = stack.ask(ROBOT_POSTURE.build(**name), payload)
        assert not ok and Refused.decode(raw).code == "malformed"
        ok, raw = stack.ask(ROBOT_RESET.build(**name), payload)
        assert not ok and Refused.decode(raw).code == "malformed"
        for key in (
            ROBOT_HEARTBEAT, ROBOT_ESTOP, ROBOT_STATE, ROBOT_EXECUTE, ROBOT_POSTURE, ROBOT_RESET
        ):  # fmt: skip
            stack.session.put(key.build(**name), payload)
        stack.session.put(ROBOT_OUTCOME.build(execution="x", **name), payload)
        stack.session.put(ROBOT_OUTCOME_ACK.build(execution="x", **name), payload)
        list(
            stack.session.get(
                ROBOT_OUTCOME.build(execution="x", **name), payload=payload, timeout=2
            )
        )
    seq = stack.state.seq
    stack.wait(lambda: stack.state.seq > seq + 5 and stack.alive, "the bridge to keep publishing")
    assert still(stack) == before


def test_if_the_bridge_dies_the_robot_stops_within_a_moment(robot):
    reply = robot.execute(sample_kick(), 0.5)
    robot.wait_running(reply.execution, 0.2)
    generator = robot.mock.world.generator

    def moving() -> bool:
        before = generator.commands()
        time.sleep(0.05)
        return not np.array_equal(before, generator.commands())

    assert moving()
    killed = time.monotonic()
    robot.kill_bridge()
    wait_for(lambda: not moving(), "the robot to run out of motion", 3.0)
    ran_on = time.monotonic() - killed
    print(f"\nthe robot stopped {ran_on:.2f} s after the bridge was killed (streamed 0.04 s ahead)")
    assert ran_on < 0.5
    assert not [o for o in robot.outcomes.get(reply.execution, []) if o.final]
    robot.start_bridge()
    assert not robot.state.busy
    reported = robot.final_outcome(reply.execution)
    assert reported.state == "aborted" and "bridge stopped during this execution" in reported.reason
    assert not (robot.workdir / f"{robot.robot}.running.json").exists()


def test_a_finished_execution_leaves_nothing_for_a_restarted_bridge_to_report(robot):
    """Once the evolver (here the stack) has acknowledged the final outcome."""
    reply = robot.execute(arm_swing(), 0.5)
    assert robot.final_outcome(reply.execution).state == "transferred"
    robot.wait_state(lambda s: not s.busy, "the bridge to finish its books")
    outbox = robot.workdir / f"{robot.robot}.outcomes"
    wait_for(lambda: not list(outbox.glob("*.outcome")), "the acknowledged outcome forgotten")
    robot.kill_bridge()
    robot.start_bridge()
    late = list(robot.session.get(ROBOT_OUTCOME.wildcard(robot=robot.robot), timeout=5))
    assert [r.ok for r in late if r.ok is not None] == []


@pytest.mark.world
def test_the_link_presents_credentials_and_reconnects_by_itself(stack, tmp_path):
    """NAOqi 2.8+ wants a user and token; the mock takes any, so this shows the session
    connects with an authenticator set, and comes back after the link is dropped."""
    token = tmp_path / "token"
    token.write_text("s3cret\n")
    link = NaoqiLink(stack.naoqi_url, Credentials.from_file("nao", token), retry_s=0.05)
    link.start()
    try:
        assert link.connected_event.wait(10)
        assert link.call(lambda s: s.posture.getPostureList())[0] == "StandInit"
        generation = link.call(lambda s: s.generation)
        link.mark_lost(generation)
        assert link.connected_event.wait(10) and link.alive()
        assert link.call(lambda s: s.generation) == generation + 1
    finally:
        link.close()
    with pytest.raises(LinkDown, match="is down"):
        link.call(lambda s: s.motion.killAll())
    token.write_text("")
    with pytest.raises(InputError, match="token file is empty"):
        Credentials.from_file("nao", token)


@pytest.mark.world
def test_the_bridge_command_refuses_bad_options(tmp_path):
    key = tmp_path / "k"
    key.write_text("ab" * 32)
    key.chmod(0o600)
    loose = tmp_path / "loose"
    loose.write_text("ab" * 32)
    loose.chmod(0o644)
    base = ["--robot", "r1", "--target", "mock", "--ticket-key", str(key)]
    for args, message in [
        (
            ["--robot", "r1", "--target", "mock", "--ticket-key", str(tmp_path / "none")],
            "cannot read the ticket key",
        ),
        (["--robot", "r1", "--target", "mock", "--ticket-key", str(loose)], "chmod 600"),
        ([*base, "--max-speed", "2"], "--max-speed must be in"),
        ([*base, "--lead", "3"], "--lead must be in"),
        (["--robot", "r/1", "--target", "mock", "--ticket-key", str(key)], "must be letters"),
        ([*base, "--naoqi-user", "nao"], "go together"),
    ]:
        done = subprocess.run(
            [sys.executable, "-m", "nao_bridge.cli", *args], capture_output=True, text=True
        )
        assert done.returncode == 2 and message in done.stderr, (args, done.stderr)


@pytest.fixture
def killable(tmp_path):
    with RobotStack(
        tmp_path, bridge_args=("--on-stop", "relax"), mock_process=True, **PLAYBACK
    ) as s:
        s.heartbeats(True)
        yield s


@pytest.mark.world
def test_the_mock_killed_mid_execution_aborts_and_the_bridge_recovers(killable):
    s = killable
    reply = s.execute(sample_kick(), 0.5)
    s.wait_running(reply.execution, 0.1)
    s.kill_mock_process()
    outcome = s.final_outcome(reply.execution)
    assert outcome.state == "aborted" and "NAOqi link" in outcome.reason
    s.wait(lambda: not s.state.connected and not s.state.busy, "the state to show the lost link")
    refused = s.execute(sample_kick(), 0.5)
    assert isinstance(refused, Refused) and refused.code == "disconnected"
    s.start_mock_process()
    s.wait_state(lambda st: st.connected, "the bridge to reconnect")
    again = s.execute(sample_kick(), 0.5)
    assert isinstance(again, Accepted)
    s.wait_running(again.execution)
    s.estop()
    assert s.final_outcome(again.execution).state == "aborted"
    s.wait(lambda: max(s.state.stiffness) == 0.0, "the robot to relax (--on-stop relax)")
    assert s.naoqi("ALMotion").getStiffnesses("Body") == [0.0] * 26


@pytest.mark.world
@pytest.mark.slow
def test_the_robot_benchmark_reports_every_number():
    done = subprocess.run(
        [sys.executable, "-m", "lab.bench.robot_timing", "--trials", "1", "--seconds", "1"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    print("\n" + done.stdout)
    lines = done.stdout.splitlines()
    assert [line.split(":")[0].strip() for line in lines] == [
        "qi getAngles round trip",
        "state rate",
        "mock world control rate",
        "execute round trip",
        "e-stop to killAll",
        "e-stop to standstill",
    ], "the report is alone on stdout (libqi's logs go elsewhere)"


@pytest.mark.world
def test_the_bridge_logs_the_operator_taking_and_letting_go_of_the_dead_man(stack):
    def count(text: str) -> int:
        return sum(text in line for line in list(stack.bridge_log))

    stack.heartbeats(True)
    before = count("harness let go of the dead-man")
    stack.heartbeats(False)
    wait_for(lambda: count("harness let go") > before, "the let-go logged", 5)
    before = count("harness holds the dead-man")
    stack.heartbeats(True)
    wait_for(lambda: count("harness holds the dead-man") > before, "the operator logged", 5)


@pytest.mark.world
def test_with_exit_with_parent_the_bridge_stops_when_its_parent_dies(tmp_path):
    """The demo starts its bridge so: a console killed outright leaves no bridge behind."""
    key, log = tmp_path / "ticket.key", tmp_path / "bridge.log"
    load_or_create_key(key)
    bridge = [sys.executable, "-m", "nao_bridge.cli", "--naoqi", "tcp://127.0.0.1:1"]
    bridge += ["--robot", "orphan", "--target", "mock", "--ticket-key", str(key)]
    bridge += ["--exit-with-parent", "-e", "tcp/127.0.0.1:1"]
    parent = subprocess.Popen(
        ["sh", "-c", f"{shlex.join(bridge)} 2>{log} & echo $!; sleep 60"],
        stdout=subprocess.PIPE,
        text=True,
    )
    pid = int(parent.stdout.readline())
    wait_for(lambda: log.exists() and "(mock) is up" in log.read_text(), "the bridge", 20)
    parent.kill()  # as a console killed outright: no signal reaches the bridge
    parent.wait()

    def gone() -> bool:
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
        except FileNotFoundError:
            return True

    try:
        wait_for(gone, "the orphaned bridge to stop", 10)
    finally:
        if not gone():
            os.kill(pid, signal.SIGKILL)
    assert "stopped" in log.read_text()  # cleanly: the kernel's SIGTERM or its own watch


def test_the_journal_reports_a_left_execution_and_drops_a_broken_record(tmp_path):
    from nao_bridge.journal import Journal

    path = tmp_path / "r.running.json"
    journal = Journal(path)
    ex = Execution("e1", "r", "c1", "ab" * 32, "mock", 0.5, Timeline(sample_kick(), 0.5), 10.0)
    journal.begin(ex)
    left = journal.leftover()
    assert left is not None and (left.execution, left.state, left.candidate) == (
        "e1",
        "aborted",
        "c1",
    )
    assert path.exists(), "kept until the outcome is out"
    journal.clear()
    assert journal.leftover() is None
    for broken in ("{not json", '{"execution": "e2", "started": "noon"}', "[1, 2]"):
        path.write_text(broken)
        assert journal.leftover() is None and not path.exists(), broken
    journal.begin(ex)
    ex.finish("transferred")
    journal.finish(ex.outcome(final=True).encode())
    kept = journal.leftover()
    assert kept is not None and (kept.execution, kept.state) == ("e1", "transferred")
    journal.clear()
    assert not path.exists()


def test_an_execution_reports_what_it_cost_the_robot_per_joint(robot):
    reply = robot.execute(arm_swing(), 0.5)
    s = robot.final_outcome(reply.execution).summary
    assert len(s.peak_temperature) == len(s.peak_current) == len(s.joint_load) == 24
    assert min(s.peak_temperature) >= 25.0  # the mock's motors start at its 30 deg C ambient
    shoulder = JOINT_NAMES.index("LShoulderPitch")
    assert s.peak_current[shoulder] > 0 and s.joint_load[shoulder] > 0
    # The load is the current's integral: at most the peak over the time it ran.
    assert all(
        load <= peak * (s.duration_s + 1.5)
        for load, peak in zip(s.joint_load, s.peak_current, strict=True)
    )


def test_the_mock_puts_the_ball_back_before_each_play_and_measures_how_far_it_went(robot):
    """What the robot's adaptation learns from. The sample kick meets the ball late in its
    motion time: a ticket of its own plays 3 s of it."""
    spot = robot.mock.world.snapshot.ball.copy()
    kick = robot.execute(sample_kick(), 0.5, robot.ticket(sample_kick(), 0.5, episode_s=3.0))
    assert isinstance(kick, Accepted), kick
    kicked = robot.final_outcome(kick.execution)
    assert kicked.state == "transferred", kicked.reason
    away = robot.mock.world.snapshot.ball
    assert kicked.summary.ball_m == pytest.approx(away[0] - spot[0], abs=0.02)
    # It met the ball (how far it went depends on how the stream kept time: 0.08-0.5 m).
    assert kicked.summary.ball_m > 0.03
    swing = robot.execute(arm_swing(), 0.5)
    still = robot.final_outcome(swing.execution).summary.ball_m
    assert still is not None and abs(still) < 0.02  # the arms do not reach the ball
    assert np.allclose(robot.mock.world.snapshot.ball[:2], spot[:2], atol=0.02)


@pytest.mark.world
def test_a_hot_joint_refuses_executions_with_its_name_and_the_state_says_so(tmp_path):
    """The mock's motors sit at 30 deg C: with a limit of 25 every joint is too hot."""
    args = ("--max-joint-temperature", "25")
    with RobotStack(tmp_path, bridge_args=args, **PLAYBACK) as stack:
        stack.heartbeats(True)
        state = stack.wait_state(lambda s: s if s.health else None, "the state's health")
        assert state.hottest_joint in JOINT_NAMES and state.max_temperature >= 29.0
        assert "above the limit of 25" in state.health
        before = still(stack)
        refused = stack.execute(sample_kick(), 0.5)
        assert isinstance(refused, Refused) and refused.code == "health"
        # The hottest joint may change between the state read and the refusal: each
        # names the joint that was hottest when it was made.
        hot = re.match(r"(\w+) is at (\d+) deg C, above the limit of 25", refused.reason)
        assert hot and hot[1] in JOINT_NAMES and int(hot[2]) >= 25, refused.reason
        assert "cool down" in refused.reason
        assert still(stack) == before


@pytest.mark.world
def test_falls_in_the_last_hour_refuse_executions_and_survive_a_killed_bridge(tmp_path):
    args = ("--max-falls-per-hour", "1")
    with RobotStack(tmp_path, bridge_args=args, **PLAYBACK) as stack:
        stack.heartbeats(True)
        reply = stack.execute(bow(), 0.5)
        assert stack.final_outcome(reply.execution).state == "fell"
        fallen = stack.wait_state(lambda s: s if s.falls_last_hour else None, "the fall counted")
        assert "fell 1 time in the last hour (limit 1)" in fallen.health
        done = stack.posture(PostureRequest("posture", "StandInit", 0.3, "tester"))
        assert isinstance(done, PostureDone) and done.reached  # standing up stays allowed
        stack.wait_state(lambda s: not s.fallen and s.tilt < 15, "the robot back up")
        refused = stack.execute(sample_kick(), 0.5)
        assert isinstance(refused, Refused) and refused.code == "health", refused
        assert "check it and its floor" in refused.reason
        stack.kill_bridge()  # kill -9: the count is on disk
        stack.start_bridge()
        stack.heartbeats(True)
        again = stack.execute(sample_kick(), 0.5)
        assert isinstance(again, Refused) and again.code == "health", again
        assert (stack.workdir / "mock1.falls").read_text().count("\n") == 1
