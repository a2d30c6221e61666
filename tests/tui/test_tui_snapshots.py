"""Snapshots of the console's main views, from fixed (constructed) messages, with the
app's test switch on: no Zenoh, no timers, no animations, a fixed clock."""

from __future__ import annotations

import time

import pytest
from textual.pilot import Pilot

from models.robot.joints import JOINT_NAMES, STAND_INIT
from models.wire.candidates import CandidateView
from models.wire.codec import Fields
from models.wire.robot_protocol import Outcome, RobotState
from models.wire.telemetry import Progress, Status
from models.wire.tracking import Summary
from tui.cli import DualsimApp, make_app
from tui.messages import (
    CandidatesListed,
    OutcomeSeen,
    RobotPresence,
    RobotStateSeen,
    StatusReply,
    WorkerPresence,
)
from tui.options import ConsoleOptions

T0 = 1_800_000_000.0
SIZE = (120, 36)


@pytest.fixture(autouse=True)
def utc(monkeypatch: pytest.MonkeyPatch) -> None:
    """The log's clock times, the same on every machine."""
    monkeypatch.setenv("TZ", "UTC")
    time.tzset()


def console() -> DualsimApp:
    return make_app(ConsoleOptions(live=False, clock=lambda: T0, operator="tester"))


def progress(g: int) -> Progress:
    best = 500.0 + 60.0 * g
    return Progress(
        "demo", g, 80, best, 0.6 * best, 200.0 + g, "0" * 104, 23, 1, 15.5, 2, 160.0 - 2 * g, T0
    )


STATUS = Status(
    run="demo",
    state="running",
    config={"engine": "mujoco", "population": 24, "gate": {"threshold": 800.0, "max_speed": 0.5}},
    settings={},
    history=tuple(progress(g) for g in range(20)),
    workers=(
        {"id": "demo-local-0", "host": "demo-local", "alive": True, "evaluations": 240,
         "evals_per_s": 8.1, "failures": 0, "role": "primary"},
        {"id": "demo-local-1", "host": "demo-local", "alive": False, "evaluations": 200,
         "evals_per_s": 7.4, "failures": 1, "role": "primary"},
        {"id": "demo-validate-bullet-0", "host": "demo-validate-bullet", "alive": True,
         "evaluations": 15, "evals_per_s": 3.2, "failures": 0, "role": "validation (bullet)"},
    ),
)  # fmt: skip


def trial(k: int, fell: bool) -> dict:
    return {
        "stage": 0,
        "trial": k,
        "speed": 0.25,
        "engine": "bullet",
        "scenario": {"friction": 0.9 + 0.05 * k, "mass_scale": 1.01, "latency": 0.01 * k},
        "episode": {
            "engine": "bullet",
            "fitness": 300.0 if fell else 880.0 + 10 * k,
            "upright_time": 2.5 if fell else 5.0,
            "fell": fell,
            "fall_cause": "tilt" if fell else "",
            "ball_dx": 0.7,
            "ball_dy": 0.0,
            "max_tilt": 44.0 if fell else 12.0,
            "steps": 1000,
            "wall_s": 0.2,
        },
    }


def candidate(cid: str, g: int, state: str, verdict: str | None, reason: str, falls: int):
    return {
        "id": cid,
        "state": state,
        "verdict": verdict,
        "reason": reason,
        "generation": g,
        "fitness": 500.0 + 60.0 * g,
        "genome": "0" * 104,
        "motion_hash": cid[-8:] * 8,
        "speeds": [
            {
                "speed": 0.25,
                "verdict": verdict,
                "reason": reason,
                "reference_fitness": 820.0,
                "predicted_ball_dx": 0.7,
            },
            {
                "speed": 0.5,
                "verdict": "unstable",
                "reason": "stage 1 (bullet): 5 of 6 fell",
                "reference_fitness": 900.0,
                "predicted_ball_dx": 1.1,
            },
        ]
        if verdict
        else [],
        "trials": [trial(k, k < falls) for k in range(5)] if verdict else [],
        "executions": [],
        "history": [],
    }


CANDIDATES = [
    candidate("c0005-0a1b2c3d", 5, "validated", "validated", "stage 1 (bullet): no falls", 0),
    candidate("c0009-5af8d9b1", 9, "marginal", "marginal", "stage 1 (bullet): 1 of 5 fell", 1),
    candidate("c0012-ff2c5eca", 12, "unstable", "unstable", "stage 1 (bullet): 4 of 5 fell", 4),
    candidate("c0019-072ad104", 19, "validating", None, "", 0),
]
CANDIDATES[0]["executions"] = [
    {"id": "9f3e2a1b0c4d", "robot": "mock", "target": "mock", "speed": 0.25,
     "state": "transferred", "started": T0,
     "summary": {"duration_s": 20.0, "samples": 2000, "rms_error": 0.021, "max_error": 0.08,
                 "joint_rms": [], "max_tilt_deg": 9.0, "trajectory": None, "reason": ""}},
]  # fmt: skip
VIEWS = [CandidateView.from_fields(Fields(c, "candidate")) for c in CANDIDATES]


def robot_state(joints=STAND_INIT, **changes) -> RobotState:
    fields = {
        "robot": "mock",
        "target": "mock",
        "time": T0,
        "seq": 1,
        "connected": True,
        "joints": [float(q) for q in joints],
        "stiffness": [1.0] * len(JOINT_NAMES),
        "imu": [0.01, 0.05],
        "tilt": 2.9,
        "fallen": False,
        "busy": False,
        "execution": "",
        "progress": 0.0,
        "heartbeat_age": -1.0,
        "max_speed": 0.5,
    }
    return RobotState(**(fields | changes))


async def feed(pilot: Pilot, *messages: object) -> None:
    for m in messages:
        pilot.app.post_message(m)
    await pilot.pause()


async def live_data(pilot: Pilot) -> None:
    await feed(
        pilot,
        StatusReply(STATUS),
        WorkerPresence("mujoco", "demo-local-0", True),
        WorkerPresence("bullet", "demo-validate-bullet-0", True),
        CandidatesListed(VIEWS),
        RobotPresence("mock", True),
        RobotStateSeen(robot_state()),
    )


def test_snapshot_nothing_found_yet(snap_compare):
    assert snap_compare(console(), terminal_size=SIZE)


def test_snapshot_run_view(snap_compare):
    assert snap_compare(console(), terminal_size=SIZE, run_before=live_data)


def test_snapshot_gate_view(snap_compare):
    async def gate(pilot: Pilot) -> None:
        await live_data(pilot)
        await pilot.press("2")

    assert snap_compare(console(), terminal_size=SIZE, run_before=gate)


@pytest.mark.asyncio
async def test_f_shows_only_the_playable_candidates_and_every_count():
    app = console()
    async with app.run_test(size=SIZE) as pilot:
        await live_data(pilot)
        await pilot.press("2")
        table = app.gate_view.table
        assert table.row_count == len(VIEWS)
        counts = "4 candidates: 1 validated, 1 marginal, 1 unstable, 1 validating · all shown"
        assert counts in str(app.gate_view.counts.content)
        await pilot.press("f")
        assert [str(k.value) for k in table.rows] == ["c0005-0a1b2c3d"]  # validated at 0.25
        assert "1 playable shown" in str(app.gate_view.counts.content)
        await pilot.press("f")
        assert table.row_count == len(VIEWS)


def test_snapshot_robot_view_mid_kick(snap_compare):
    kick = STAND_INIT.copy()
    kick[JOINT_NAMES.index("RHipPitch")] = -0.9
    kick[JOINT_NAMES.index("RKneePitch")] = 0.3
    kick[JOINT_NAMES.index("LShoulderPitch")] = 0.4

    async def robot(pilot: Pilot) -> None:
        await live_data(pilot)
        await pilot.press("2", "3")
        running = Outcome(
            "5e6f7a8b9c0d", "mock", "c0005-0a1b2c3d", "ab" * 32, "mock", 0.25, "running", 0.4,
            "", T0, Summary(),
        )  # fmt: skip
        state = robot_state(kick, busy=True, execution="5e6f7a8b9c0d", progress=0.4, tilt=8.0)
        await feed(pilot, OutcomeSeen(running), RobotStateSeen(state))
        await feed(pilot, RobotStateSeen(state))  # the next state, after the layout settled

    assert snap_compare(console(), terminal_size=SIZE, run_before=robot)


def test_snapshot_robot_fallen(snap_compare):
    async def fallen(pilot: Pilot) -> None:
        await live_data(pilot)
        await pilot.press("3")
        await feed(pilot, RobotStateSeen(robot_state(imu=[0.1, 1.45], tilt=83.0, fallen=True)))

    assert snap_compare(console(), terminal_size=SIZE, run_before=fallen)


def test_snapshot_log_view(snap_compare):
    async def log(pilot: Pilot) -> None:
        await live_data(pilot)
        await pilot.press("4")

    assert snap_compare(console(), terminal_size=SIZE, run_before=log)


def test_snapshot_a_real_nao_asks_first(snap_compare):
    async def ask(pilot: Pilot) -> None:
        await live_data(pilot)
        nao = robot_state(robot="nao1", target="nao")
        await feed(pilot, RobotPresence("nao1", True), RobotStateSeen(nao))
        await pilot.press("2", "t", "e")  # the first candidate is validated

    assert snap_compare(console(), terminal_size=SIZE, run_before=ask)
