"""NAOqi users' own scripts (tests/data/naoqi_scripts, one per style) run unchanged
against the mock robot, each as its own process over the NAOqi protocol."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import qi

from sims.mock_robot.server import MockRobot

SCRIPTS = Path(__file__).parents[1] / "data" / "naoqi_scripts"
#: libqi's own log lines on stdout ("[W] 1797313489.08 32265 qi.path...: ...").
QI_LOG = re.compile(r"^\[[A-Z]\] \d")


def run(robot: MockRobot, script: str) -> list[str]:
    """Run a script on a robot standing at StandInit; its printed lines."""
    robot.world.reset()
    host, port = robot.url.removeprefix("tcp://").rsplit(":", 1)
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / script), "--ip", host, "--port", port],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return [line for line in done.stdout.splitlines() if not QI_LOG.match(line)]


def numbers(line: str) -> list[float]:
    return [float(w) for w in line.split()[1:]]


def test_a_choregraphe_simplified_export_plays_to_its_last_keys(robot):
    (line,) = run(robot, "choregraphe_simplified.py")
    assert numbers(line) == pytest.approx([0.0, 1.4, 0.25], abs=0.01)


def test_a_choregraphe_bezier_export_plays_to_its_last_keys(robot):
    (line,) = run(robot, "choregraphe_bezier.py")
    assert numbers(line) == pytest.approx([1.4, -1.0, 0.25], abs=0.01)


def test_an_init_pose_script_over_the_26_joint_body(robot):
    (line,) = run(robot, "init_pose.py")
    words = line.split()
    assert words[:2] == ["joints", "26"]
    assert float(words[3]) < 0.08, line
    assert words[4:] == ["LHand", "0.25"]


def test_a_fall_watcher_hears_the_fall_as_an_event(robot):
    lines = run(robot, "fall_watcher.py")
    assert lines[0] == "robotHasFallen True"
    assert lines[1] in ("posture LyingBelly", "posture LyingBack")


def test_a_posture_cycle_reaches_what_the_mock_can_and_hears_no_for_the_rest(robot):
    lines = run(robot, "posture_cycle.py")
    seen = {line.split()[0]: line.split()[1:] for line in lines}
    assert seen["StandInit"] == ["True", "StandInit", "Standing"]
    assert seen["Crouch"] == ["True", "Crouch", "Crouching"]
    assert seen["Sit"][0] == "False" and seen["LyingBack"][0] == "False"
    assert len(seen) == 9 and seen["rest"] == ["False"]


def test_a_sensor_logger_reads_joint_inertial_foot_and_motor_keys(robot):
    lines = dict(line.split(" ", 1) for line in run(robot, "sensor_logger.py"))
    assert lines["keys"] == "10"
    knee, hand = (float(w) for w in lines["knee"].split(" hand "))
    assert knee == pytest.approx(0.70, abs=0.05) and hand == pytest.approx(0.25, abs=0.01)
    assert float(lines["accz"]) == pytest.approx(-9.8, abs=0.6)
    assert float(lines["weight"]) == pytest.approx(5.3, abs=0.5)
    assert 25 <= float(lines["temperature"]) <= 80
    assert lines["contact"] == "1" and lines["marker"] == "1"


#: qi gives every object its own methods (metaObject, registerEvent, ...) below this uid.
FIRST_SERVICE_METHOD_UID = 100


def test_the_reference_lists_every_method_the_mock_serves_and_no_other(robot):
    readme = (Path(__file__).parents[2] / "docs/reference/mock-robot.md").read_text()
    table = readme[readme.index("| service | methods |") :]
    table = table[: table.index("\n\n")]
    listed = {
        (row.split("|")[1].strip().split(",")[0], name)
        for row in table.splitlines()[2:]
        for name in re.findall(r"`(\w+)`", row.split("|")[2])
    }
    session = qi.Session()
    session.connect(robot.url)
    try:
        served = {
            (service, m["name"])
            for service in (
                "ALMotion",
                "ALRobotPosture",
                "ALMemory",
                "ALAutonomousLife",
                "DualsimField",
            )
            for uid, m in session.service(service).metaObject()["methods"].items()
            if uid >= FIRST_SERVICE_METHOD_UID
        }
    finally:
        session.close()
    assert served == listed
