"""Finding 6: the e-stop latches (ISO 13850). After an e-stop the bridge refuses every
execution and posture command until a console resets it explicitly, and the reset moves
nothing; an execution asked for as the e-stop lands is either stopped by it or refused,
never left streaming; a posture move under way is cancelled by it."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from models.motion.keyframes import sample_kick
from models.wire.posture import PostureDone, PostureRequest
from models.wire.robot_protocol import Accepted, Refused
from tools.doubles.motions import arm_swing
from tools.doubles.robot_stack import RobotStack, wait_for


def quiet(stack: RobotStack, still: Callable, seconds: float = 0.3) -> None:
    """Nothing the robot is told changes for ``seconds``."""
    before = still(stack)
    time.sleep(seconds)
    assert still(stack) == before, "the robot moved after the e-stop"


def test_after_an_e_stop_everything_is_refused_until_a_reset_that_moves_nothing(robot, still):
    reply = robot.execute(arm_swing(), 0.5)
    assert isinstance(reply, Accepted), reply
    robot.wait_running(reply.execution, 0.2)
    robot.estop("the operator saw a cable")
    assert robot.final_outcome(reply.execution).state == "aborted"
    robot.wait_state(lambda s: not s.busy, "the bridge to finish the abort")
    robot.mock.world.reset()  # the robot back at StandInit: only the latch stands in the way
    robot.wait_state(lambda s: not s.fallen, "the robot standing")
    before = still(robot)
    for _ in range(3):
        again = robot.execute(sample_kick(), 0.5)
        assert isinstance(again, Refused), f"an execution ran after the e-stop: {again}"
        assert again.code == "estop" and "reset it from a console" in again.reason, again
    from models.wire.reset import ResetDone  # the reset: new with the latch

    posture = robot.posture(PostureRequest("posture", "Crouch", 0.3, "tester"))
    assert isinstance(posture, Refused) and posture.code == "estop", posture
    assert robot.state.estop == "harness: the operator saw a cable"
    assert still(robot) == before
    done = robot.reset_estop()
    assert done == ResetDone(robot.robot, "harness: the operator saw a cable")
    robot.wait_state(lambda s: not s.estop, "the state to show the latch released")
    quiet(robot, still, 0.5)  # the reset itself started nothing
    assert still(robot) == before
    assert robot.reset_estop().was == "", "a second reset finds nothing latched"
    resumed = robot.execute(sample_kick(), 0.5)
    assert isinstance(resumed, Accepted), resumed
    assert robot.final_outcome(resumed.execution).state == "transferred"


def test_an_execute_racing_the_e_stop_never_streams(robot, still):
    outcomes = []
    for trial in range(8):
        robot.reset_robot()
        ticket = robot.ticket(sample_kick(), 0.5)
        start = threading.Barrier(2)
        replies: list = []

        def ask(ticket=ticket, start=start, replies=replies, trial=trial) -> None:
            start.wait()
            time.sleep(0.0005 * trial)  # from just before to just after the stop
            replies.append(robot.execute(sample_kick(), 0.5, ticket=ticket))

        asker = threading.Thread(target=ask)
        asker.start()
        start.wait()
        robot.estop(f"race {trial}")
        asker.join(15)
        (reply,) = replies
        if isinstance(reply, Accepted):
            outcome = robot.final_outcome(reply.execution)
            assert outcome.state == "aborted" and "e-stop" in outcome.reason, outcome
            outcomes.append("accepted, then stopped")
        else:
            assert reply.code in ("estop", "busy"), reply
            outcomes.append(f"refused ({reply.code})")
        robot.wait_state(lambda s: not s.busy, "the bridge idle")
        quiet(robot, still)
    print("\n" + ", ".join(outcomes))


def test_a_posture_move_under_way_is_cancelled_by_the_e_stop(robot, still):
    replies: list = []
    slow = threading.Thread(
        target=lambda: replies.append(robot.posture(PostureRequest("posture", "Crouch", 0.05)))
    )
    n = robot.motion_commands()
    slow.start()
    robot.wait(lambda: robot.motion_commands() > n, "the posture move to start")
    time.sleep(0.3)
    robot.estop("during a posture move")
    slow.join(30)
    (stopped,) = replies
    assert isinstance(stopped, Refused), f"the posture move went on: {stopped}"
    assert stopped.code == "estop" and "stopped part way" in stopped.reason, stopped
    quiet(robot, still)
    assert robot.naoqi("ALRobotPosture").getPosture() != "Crouch"


def test_an_e_stop_during_a_stand_up_from_the_floor_stops_it(robot, still):
    """The mock lies still for a second before it gets up: a stop sent then must still
    stop the move the NAOqi call starts afterwards."""
    robot.naoqi("ALMotion").setStiffnesses("Body", 0.0)
    robot.wait_state(lambda s: s.fallen, "the robot to collapse")
    replies: list = []
    up = threading.Thread(
        target=lambda: replies.append(robot.posture(PostureRequest("posture", "StandInit", 0.3)))
    )
    kills = robot.mock.world.generator.kills
    up.start()
    time.sleep(0.3)
    sent = time.monotonic()
    robot.estop("while it lay on the floor")
    wait_for(lambda: any(t >= sent for t in list(kills)), "the killAll", 5)
    up.join(30)
    (reply,) = replies
    assert not (isinstance(reply, PostureDone) and reply.reached), "it stood up after the e-stop"
    assert isinstance(reply, Refused) and reply.code == "estop", reply
    quiet(robot, still)
    assert not robot.mock.world.generator.busy()


def test_the_latch_outlives_a_killed_bridge(robot):
    robot.estop("before the crash")
    latch = robot.workdir / f"{robot.robot}.estop"
    wait_for(latch.exists, "the latch on disk", 5)
    robot.kill_bridge()
    robot.start_bridge()
    robot.heartbeats(True)
    state = robot.wait_state(lambda s: s, "the restarted bridge's state")
    assert state.estop == "harness: before the crash"
    refused = robot.execute(sample_kick(), 0.5)
    assert isinstance(refused, Refused) and refused.code == "estop", refused
    robot.reset_estop()
    assert not latch.exists()
