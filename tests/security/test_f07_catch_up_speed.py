"""Finding 7: no motion at more than the ticket's speed fraction of any joint's limit,
lag or not. The bridge is stalled mid-motion (SIGSTOP, as a loaded machine or a swap
storm stalls it) while the robot holds the last pose it was sent and the timeline runs
on; when the bridge resumes, the robot is far behind. Every control tick of the mock
robot's motion generator is checked: no joint is commanded faster than speed x limit."""

from __future__ import annotations

import os
import signal
import time

from models.motion.timeline import Timeline
from models.robot.joints import MAX_VELOCITY
from models.wire.robot_protocol import Accepted
from tools.doubles.motions import arm_swing

#: How long the bridge is stalled: well under its 1-s dead-man, so the motion goes on.
STALL_S = 0.5


def test_a_stalled_bridge_catches_up_at_no_more_than_the_ticket_speed(robot, commanded):
    speed, motion = 0.25, arm_swing()
    own = float((Timeline(motion, speed).peak_velocity() / MAX_VELOCITY).max())
    assert own < speed, "the motion itself is within the speed: only a catch-up could exceed it"
    with commanded(robot.mock.world) as watch:
        reply = robot.execute(motion, speed)
        assert isinstance(reply, Accepted), reply
        robot.wait_running(reply.execution, 0.3)
        before = robot.commanded()
        os.kill(robot.bridge.pid, signal.SIGSTOP)
        try:
            time.sleep(STALL_S)  # the fault: the bridge stands still this long
            held = robot.commanded()
        finally:
            os.kill(robot.bridge.pid, signal.SIGCONT)
        outcome = robot.final_outcome(reply.execution)
    assert (abs(held - before)).max() < 0.2, "the robot ran on only the streamed lead"
    peak = watch.peak()
    print(
        f"\nspeed {speed}: the motion needs {own:.3f} of a joint's limit; after a "
        f"{STALL_S:g}-s stall the fastest command was {peak:.3f} ({outcome.state})"
    )
    assert peak <= speed * 1.001, f"a joint was commanded at {peak:.2f} of its limit"
