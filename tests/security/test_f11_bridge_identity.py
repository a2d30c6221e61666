"""Finding 11, the bridge's part: one bridge per robot name, and a ``--target`` that is
asked of the robot rather than declared. A second bridge for a robot that has one must
refuse to start (two would both answer ``execute``); a bridge told ``--target nao`` on
the mock robot (or ``mock`` on a NAO) must refuse, since the target decides which
tickets it takes and whether the console asks before the robot moves."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator

import pytest

from models.motion.keyframes import sample_kick
from models.wire.robot_protocol import Accepted
from runtime.zenoh_cli import free_endpoint
from tools.doubles.robot_stack import RobotStack

#: How long a bridge that should refuse may take to say so (s): a generous bound.
REFUSE_S = 30.0


@pytest.fixture
def listening(tmp_path, bridge_args) -> Iterator[RobotStack]:
    """A stack whose bridge listens on loopback too, so that other peers find it."""
    with RobotStack(tmp_path, bridge_args=(*bridge_args, "-l", free_endpoint())) as s:
        s.heartbeats(True)
        yield s


def bridge(
    stack: RobotStack, robot: str, target: str, args: tuple[str, ...]
) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "nao_bridge.cli", "--naoqi", stack.naoqi_url]
    cmd += ["--robot", robot, "--target", target, "--ticket-key", str(stack.key_file)]
    cmd += ["-e", stack.endpoint, "-l", free_endpoint(), *args]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def refusal(proc: subprocess.Popen[str]) -> tuple[int | None, str]:
    """(exit code, stderr) of a bridge that should refuse; (None, ...) if it kept running."""
    try:
        _, err = proc.communicate(timeout=REFUSE_S)
        return proc.returncode, err
    except subprocess.TimeoutExpired:
        proc.terminate()
        _, err = proc.communicate(timeout=15)
        return None, err


@pytest.mark.world
def test_a_second_bridge_for_the_same_robot_refuses_to_start(listening, bridge_args):
    code, err = refusal(bridge(listening, listening.robot, "mock", bridge_args))
    assert code == 2, f"the second bridge kept running (exit {code}):\n{err[-2000:]}"
    assert f"another bridge already serves robot {listening.robot!r}" in err, err[-2000:]
    assert listening.bridge.poll() is None, "the first bridge must keep serving"
    reply = listening.execute(sample_kick(), 0.5)
    assert isinstance(reply, Accepted), reply
    assert listening.final_outcome(reply.execution).state == "transferred"


@pytest.mark.world
def test_a_bridge_told_nao_on_the_mock_robot_refuses(listening, bridge_args):
    code, err = refusal(bridge(listening, "mock-as-nao", "nao", bridge_args))
    assert code == 2, f"the bridge drove the mock as a NAO (exit {code}):\n{err[-2000:]}"
    assert "answers as a mock robot, not as the 'nao'" in err, err[-2000:]
    assert "--target mock" in err


def test_the_robot_says_what_it_is():
    from models.robot.identity import WrongRobot, kind_of

    nao = [["Model Type", "Head Version"], ["naoH25", "VERSION_60"]]
    assert kind_of("mock", nao) == "mock", "the mock's own mark"
    assert kind_of(None, nao) == "nao"
    assert kind_of(None, [["Model Type"], ["naoH21"]]) == "nao"
    for config in ([["Model Type"], ["juliette"]], [], None, "naoH25"):
        with pytest.raises(WrongRobot, match="neither the mock robot nor a NAO"):
            kind_of(None, config)
