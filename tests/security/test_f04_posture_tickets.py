"""Finding 4: posture commands are motion. A stranger's session on the robot's Zenoh
endpoint forges the operator's heartbeat and asks for a posture; the bridge must take
no posture command without the evolver's ticket for this robot, this command and
posture and this speed, short-lived and used once; wake and rest obey the bridge's
posture speed maximum like every posture move."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import msgpack
import numpy as np
import pytest
import zenoh

from models.robot.joints import JOINT_NAMES
from models.wire.keys import ROBOT_HEARTBEAT, ROBOT_POSTURE
from models.wire.posture import PostureDone, PostureRequest
from models.wire.robot_protocol import Refused
from tools.doubles.robot_stack import RobotStack


def stranger(stack: RobotStack) -> zenoh.Session:
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("connect/endpoints", f'["{stack.endpoint}"]')
    return zenoh.open(config)


def answered(session: zenoh.Session, key: str, payload: bytes) -> list[zenoh.Reply]:
    """The replies to a query, asked again while there are none: a session just opened
    may not know the bridge's queryable yet (a bridge that never answers still fails)."""
    deadline = time.monotonic() + 30
    while not (replies := list(session.get(key, payload=payload, timeout=10))):
        assert time.monotonic() < deadline, f"nobody answered on {key}"
        time.sleep(0.1)
    return replies


def test_a_forged_heartbeat_and_a_posture_request_move_nothing(robot, still):
    """The attack of issue 27 as it was made on the demo: plain msgpack, any operator."""
    robot.heartbeats(False)
    # the harness's own last beat aged first, so a fresh one can only be the forger's
    robot.wait(lambda: robot.state.heartbeat_age > 0.5, "the harness's beat to age")
    before = still(robot)
    with stranger(robot) as s:
        beating = threading.Event()

        def forge() -> None:
            seq = 0
            while not beating.wait(0.05):
                beat = msgpack.packb(
                    {"v": 1, "kind": "heartbeat", "operator": "mallory", "seq": seq}
                )
                s.put(ROBOT_HEARTBEAT.build(robot=robot.robot), beat)
                seq += 1

        forger = threading.Thread(target=forge, daemon=True)
        forger.start()
        try:
            robot.wait(lambda: 0 <= robot.state.heartbeat_age < 0.3, "the forged heartbeat")
            for command in (
                {"command": "posture", "posture": "Crouch", "speed": 0.5},
                {"command": "rest"},
                {"command": "wake"},
            ):
                ask = msgpack.packb(
                    {"v": 1, "kind": "posture_request", "operator": "mallory", **command}
                )
                replies = answered(s, ROBOT_POSTURE.build(robot=robot.robot), ask)
                assert len(replies) == 1
                assert replies[0].ok is None, f"the bridge carried out {command}"
                refused = Refused.decode(replies[0].result.payload.to_bytes())
                assert refused.code == "ticket", refused
        finally:
            beating.set()
            forger.join(2)
    assert still(robot) == before, "the robot was moved"
    assert robot.naoqi("ALRobotPosture").getPosture() == "StandInit"


def test_a_posture_ticket_is_for_one_robot_command_posture_and_speed_once(robot, still):
    from models.gate.tickets import POSTURE_MAX_TTL_S, sign_posture

    crouch = PostureRequest("posture", "Crouch", 0.3, "tester")
    ticket = robot.posture_ticket(crouch)
    bad = {
        "other robot": robot.posture_ticket(crouch, robot="nao-7"),
        "other target": robot.posture_ticket(crouch, target="nao"),
        "other posture": robot.posture_ticket(replace(crouch, posture="Stand")),
        "other command": robot.posture_ticket(PostureRequest("rest", speed=0.3)),
        "other speed": robot.posture_ticket(replace(crouch, speed=0.2)),
        "expired": robot.posture_ticket(crouch, ttl_s=-1),
        "too long": robot.posture_ticket(crouch, ttl_s=10 * POSTURE_MAX_TTL_S),
        "other key": sign_posture(b"\x07" * 32, robot.robot, "mock", "posture", "Crouch", 0.3),
        "altered": replace(ticket, posture="Stand"),
    }
    before = still(robot)
    for name, forged in bad.items():
        reply = robot.posture(replace(crouch, ticket=forged))
        assert isinstance(reply, Refused) and reply.code == "ticket", (name, reply)
    assert still(robot) == before, "a bad ticket moved the robot"
    done = robot.posture(replace(crouch, ticket=ticket))
    assert isinstance(done, PostureDone) and done.reached, done
    robot.reset_robot()
    before = still(robot)
    again = robot.posture(replace(crouch, ticket=ticket))
    assert isinstance(again, Refused) and again.reason == "ticket was already used", again
    assert still(robot) == before


@pytest.mark.parametrize("command", ["rest", "posture"])
def test_rest_and_postures_move_no_joint_faster_than_the_speed_asked(robot, commanded, command):
    """NAOqi's own rest() goes at its own speed; the bridge's must not."""
    speed = 0.1
    request = PostureRequest(command, "Crouch" if command == "posture" else "", speed, "tester")
    with commanded(robot.mock.world) as watch:
        done = robot.posture(request, timeout=60)
    assert isinstance(done, PostureDone) and done.reached, done
    assert robot.naoqi("ALRobotPosture").getPosture() == "Crouch"
    print(f"\n{command}: fastest joint commanded at {watch.peak():.3f} of its limit")
    assert 0 < watch.peak() <= speed * 1.02, watch.peak()
    if command == "rest":
        robot.wait_state(lambda s: max(s.stiffness) == 0.0, "the robot to relax after rest")


def test_wake_stiffens_the_robot_where_it_is_and_obeys_the_speed_maximum(robot, commanded):
    too_fast = robot.posture(PostureRequest("wake", speed=0.9))
    assert isinstance(too_fast, Refused) and too_fast.code == "speed", too_fast
    arms = [
        i for i, n in enumerate(JOINT_NAMES) if n[1:].startswith(("Shoulder", "Elbow", "Wrist"))
    ]
    robot.naoqi("ALMotion").setStiffnesses(["LArm", "RArm"], 0.0)
    robot.wait_state(lambda s: min(s.stiffness) == 0.0, "the arms limp")
    time.sleep(0.5)  # the arms sag under gravity
    hung = np.array(robot.wait_state(lambda s: s, "a state").joints)[arms]
    with commanded(robot.mock.world) as watch:
        done = robot.posture(PostureRequest("wake", speed=0.2))
    assert isinstance(done, PostureDone), done
    awake = robot.wait_state(lambda s: min(s.stiffness) == 1.0 and s, "the robot stiff again")
    assert watch.peak() <= 0.2 * 1.02, watch.peak()
    moved = float(np.max(np.abs(np.array(awake.joints)[arms] - hung)))
    assert moved < 0.15, f"an arm moved {moved:.2f} rad on wake: it should hold where it hung"
