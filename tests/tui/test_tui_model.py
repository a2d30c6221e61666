"""The console's pure parts: the pictures it rebuilds from messages, the stick figure,
the command line, and the demo's run file."""

from __future__ import annotations

import numpy as np
import pytest

from deploy.authority import write_deployment
from models.errors import InputError
from models.robot.joints import JOINT_NAMES, STAND_INIT
from models.runconfig import RunConfig
from models.wire.candidates import CandidateView
from models.wire.codec import Fields
from models.wire.robot_protocol import Outcome, RobotState
from models.wire.telemetry import Progress, Status
from models.wire.tracking import Summary
from tui import figure
from tui.demo import DemoSettings
from tui.model import EVOLVER_LOST_S, Candidates, Robots, RunPicture
from tui.options import parse


def progress(g: int, run: str = "r1") -> Progress:
    return Progress(run, g, 10, 500.0 + g, 400.0, 100.0, "0" * 104, 10, 0, 5.0, 2, 9.0, 0.0)


def status(generations: int, state: str = "running") -> Status:
    config = {"engine": "mujoco", "gate": {"max_speed": 0.5}}
    history = tuple(progress(g) for g in range(generations))
    return Status("r1", state, config, {}, history, ({"id": "w"},))


def test_run_picture_takes_the_status_then_newer_progress():
    run = RunPicture()
    run.on_progress(progress(0))  # before any status: still kept
    run.on_status(status(3), now=10.0)
    assert [p.generation for p in run.history] == [0, 1, 2]
    run.on_progress(progress(3))
    run.on_progress(progress(3))  # a repeat is ignored
    run.on_progress(progress(4, run="other"))  # another run is not ours
    assert [p.generation for p in run.history] == [0, 1, 2, 3]
    run.on_status(status(3), now=11.0)  # an older status keeps what came since
    assert [p.generation for p in run.history] == [0, 1, 2, 3]
    assert run.max_speed == 0.5 and run.engine == "mujoco"


def test_the_evolver_is_missing_at_once_but_lost_only_after_a_while():
    run = RunPicture()
    assert not run.evolver_lost(0.0)
    run.on_silence(0.0)
    assert run.evolver_lost(0.0)  # never answered
    run.on_status(status(1), now=1.0)
    run.on_silence(2.0)
    assert not run.evolver_lost(2.0 + EVOLVER_LOST_S / 2)  # one missed poll is no alarm
    assert run.evolver_lost(2.0 + EVOLVER_LOST_S)


def view(state: str, verdict: str | None = None, reason: str = "", **more) -> CandidateView:
    """A candidate view as the evolver sends it, decoded as the console decodes it."""
    data = {
        "id": "c1",
        "state": state,
        "verdict": verdict,
        "reason": reason,
        "generation": 1,
        "fitness": 0.0,
        "genome": "0" * 104,
        "motion_hash": "0" * 64,
        "trials": [],
        "executions": [],
        "history": [],
    }
    return CandidateView.from_fields(Fields(data | more, "candidate"))


def test_candidates_log_each_state_change_once():
    c = Candidates()
    assert c.update(view("evolved")) == "c1 evolved"
    assert c.update(view("evolved")) is None
    assert c.update(view("validating")) == "c1 evolved -> validating"
    line = c.update(view("validated", "validated", "no falls"))
    assert line == "c1 validating -> validated: no falls"
    assert c.update(view("approved", "validated", "no falls")) == "c1 validated -> approved"


def state(fallen: bool = False, busy: bool = False) -> RobotState:
    return RobotState(
        "m",
        "mock",
        0.0,
        0,
        True,
        [0.0] * 24,
        [1.0] * 24,
        [0.0, 0.0],
        0.0,
        fallen,
        busy,
        "",
        0,
        -1,
        0.5,
    )


def outcome(execution: str, state_: str) -> Outcome:
    return Outcome(execution, "m", "c1", "h", "mock", 0.25, state_, 0.5, "", 0.0, Summary())


def test_robots_report_falls_and_running_executions():
    r = Robots()
    assert r.on_state(state(), now=0.0) is None
    assert r.on_state(state(fallen=True), now=0.1) == "robot m is down (torso tilt 0 deg)"
    assert r.on_state(state(fallen=True), now=0.2) is None
    assert r.on_state(state(), now=0.3) == "robot m is up again"
    assert r.robots["m"].silent_for(0.5) is None and r.robots["m"].silent_for(2.0) > 1.0
    assert r.on_outcome(outcome("e1", "running"))
    assert not r.on_outcome(outcome("e1", "running"))
    assert r.running("m").execution == "e1"
    assert r.on_outcome(outcome("e1", "transferred"))
    assert r.running("m") is None


def test_the_standing_figure_has_its_feet_on_the_floor_and_is_symmetric():
    points = figure.pose_points(STAND_INIT)
    assert min(p[2] for p in points.values()) == pytest.approx(0.0)
    assert points["head_top"][2] == pytest.approx(max(p[2] for p in points.values()))
    assert 0.5 < points["head_top"][2] < 0.65  # a NAO is 0.58 m tall
    assert points["l_hand"][1] == pytest.approx(-points["r_hand"][1], abs=1e-3)
    front = figure.draw(points, "front", 24, 12)
    assert all(len(row) == 24 for row in front)
    assert front[-1].strip()  # the floor


def test_a_figure_turned_by_the_imu_lies_on_the_floor():
    points = figure.pose_points(STAND_INIT, imu=[0.0, np.pi / 2])  # pitched onto its face
    assert max(p[2] for p in points.values()) < 0.3
    assert points["head_top"][0] > points["l_toe"][0] + 0.3  # head forward, feet behind


def test_the_figure_follows_the_joints():
    q = STAND_INIT.copy()
    q[JOINT_NAMES.index("RHipPitch")] = -1.2  # the right leg swings forward
    kick = figure.pose_points(q)
    stand = figure.pose_points(STAND_INIT)
    assert kick["r_toe"][0] > stand["r_toe"][0] + 0.1
    assert figure.draw(kick, "side", 20, 10) != figure.draw(stand, "side", 20, 10)


def test_command_line():
    options = parse(["--speed", "0.3", "--run-id", "r1", "--robot", "nao1", "--operator", "ann"])
    assert (options.speed, options.run, options.robot, options.operator) == (
        0.3,
        "r1",
        "nao1",
        "ann",
    )
    assert ("connect/endpoints", '["tcp/127.0.0.1:7447"]') in options.zenoh.settings
    assert ("listen/endpoints", '["tcp/127.0.0.1:0"]') in options.zenoh.settings  # loopback only
    client = parse(["-m", "client"]).zenoh.settings
    assert not [v for k, v in client if k == "listen/endpoints"]
    for bad in (["--speed", "2"], ["--robot", "a/b"], ["--demo-dir", "x"]):
        with pytest.raises(InputError):
            parse(bad)


@pytest.mark.parametrize("profile", ["secure", "lab"])
def test_the_operator_is_the_console_bundles(tmp_path, profile):
    configs = write_deployment(tmp_path, profile, "tls/localhost:7447", [], operators=("alice",))
    console = str(configs["console.alice"])
    assert parse(["-c", console]).operator == "alice"
    assert parse(["-c", console, "--operator", "alice"]).operator == "alice"
    with pytest.raises(InputError, match="the console's bundle is alice's"):
        parse(["-c", console, "--operator", "bob"])
    with pytest.raises(InputError, match="the bundle of worker, not of a console"):
        parse(["-c", str(configs["worker"])])


def test_the_demo_run_file_is_a_valid_run(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(DemoSettings().run_file())
    config = RunConfig.load(path)
    assert config.engine == "bullet" and config.gate.stages[0].engine == "mujoco"  # the paper's
    assert config.gate.threshold == 800.0 and config.gate.max_speed == 0.5


def test_a_late_console_gets_the_stored_transitions_of_candidates_it_had_not_seen():
    c = Candidates()
    c.update(view("validated", "validated", "no falls", id="known"))

    def listed(cid: str, times: list[float]) -> CandidateView:
        steps = [("", "evolved"), ("evolved", "validating"), ("validating", "validated")]
        history = [
            {"time": t, "from": f, "to": to, "cause": "why", "actor": "evolver"}
            for t, (f, to) in zip(times, steps, strict=True)
        ]
        return view("validated", "validated", "no falls", id=cid, history=history)

    past = c.catch_up(
        [listed("known", [1, 2, 3]), listed("a", [10, 30, 50]), listed("b", [20, 40, 60])]
    )
    assert [t for t, _, _ in past] == [10, 20, 30, 40, 50, 60]
    assert past[0][1:] == ("a evolved: why (evolver)", "evolved")
    assert past[1][1] == "b evolved: why (evolver)"
    assert past[2][1] == "a evolved -> validating: why (evolver)"
    assert c.catch_up([listed("a", [10, 30, 50])]) == []


def test_the_detail_pane_lists_every_stored_transition():
    from tui.views.gate import describe

    history = [
        {"time": 0.0, "from": "", "to": "evolved", "cause": "generation 3", "actor": "evolver"},
        {
            "time": 60.0,
            "from": "evolved",
            "to": "validating",
            "cause": "stage 1",
            "actor": "evolver",
        },
    ]
    pane = describe(view("validating", fitness=900.0, motion_hash="ab" * 32, history=history), "")
    assert "evolved (evolver): generation 3" in pane
    assert "evolved → validating (evolver): stage 1" in pane
