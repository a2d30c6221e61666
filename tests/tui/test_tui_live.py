"""The console against the real local stack: a real evolver with local workers, the real
mock robot and a real bridge on it (the demo launcher, with a small run and a short
motion), driven through Textual's pilot as an operator would."""

from __future__ import annotations

import contextlib
import json
import re
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import qi
import zenoh
from rich.text import Text
from textual.pilot import Pilot
from textual.widgets import DataTable

from models.wire.candidates import GateReply, GateRequest
from models.wire.keys import ROBOT_OUTCOME, ROBOT_RESET, RUN_GATE, RUN_STATUS
from models.wire.reset import EstopReset
from models.wire.robot_protocol import Outcome
from models.wire.telemetry import Status
from runtime.zenoh_cli import ZenohOptions, free_port
from tools.doubles.robot_stack import wait_for
from tui.cli import DualsimApp, make_app
from tui.demo import DemoSettings, DemoStack
from tui.dialogs import BallTravel, ConfirmNao
from tui.options import ConsoleOptions
from tui.views.robot import Figure

#: The shared stack's start counts in the first test's time.
pytestmark = [pytest.mark.world, pytest.mark.asyncio, pytest.mark.timeout(600)]

#: The falls per hour before the fall test's own bridge refuses executions.
FALL_LIMIT = 5
#: A run that has validated candidates within seconds; a bridge whose maximum speed is
#: below the gate's (so the console must offer the bridge's), which plays what the tickets
#: name (the run's 5 s of motion time and the gate's settle), and whose dead-man allows 3 s,
#: so a loaded test machine does not abort a motion under test. Its fall limit is far
#: above what all the tests together make the robot fall, and its temperature limit above
#: what the shared robot's knees reach standing through the whole module on a loaded
#: machine (the health rules are tests/nao_bridge's). The run is short, so that it ends
#: early and its evolution does not load the machine through the module.
SETTINGS = DemoSettings(
    population=12,
    generations=4,
    threshold=540.0,
    trials=3,
    primary_workers=1,
    nice=0,
    bridge_args=(
        *("--max-speed", "0.4"),
        *("--heartbeat-timeout", "3"),
        *("--max-falls-per-hour", "1000"),
        *("--max-joint-temperature", "100"),
    ),
)
SIZE = (120, 40)


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DemoStack]:
    with DemoStack(tmp_path_factory.mktemp("tui-stack"), SETTINGS) as s:
        yield s


@contextlib.contextmanager
def naoqi_service(robot: DemoStack | str, name: str) -> Iterator[Any]:
    """A service of the demo's mock robot (or the one at that NAOqi URL), straight over qi
    (as another NAOqi client), once the robot listens (it may have just started)."""
    url = robot if isinstance(robot, str) else robot.naoqi_url
    deadline = time.monotonic() + 60
    while True:
        session = qi.Session()
        try:
            session.connect(url)
            service = session.service(name)
            break
        except RuntimeError:
            session.close()
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    try:
        yield service
    finally:
        session.close()


def console(stack: DemoStack) -> DualsimApp:
    """A console on the shared stack, whose mock robot is first stood up if an earlier
    test's motion left it fallen (the bridge rightly refuses to move a fallen robot), and
    whose bridge's e-stop is reset if an earlier test left it latched."""
    with naoqi_service(stack, "ALMemory") as memory:
        fallen = memory.getData("robotHasFallen")
    if fallen:
        with naoqi_service(stack, "ALRobotPosture") as posture:
            posture.goToPosture("StandInit", 1.0)
    with zenoh.open(stack.zenoh_options(listen=False).apply(zenoh.Config)) as s:
        key = ROBOT_RESET.build(robot=stack.settings.robot)
        list(s.get(key, payload=EstopReset("tests").encode(), timeout=10))
    return make_app(
        ConsoleOptions(
            zenoh=stack.zenoh_options(listen=False),
            run=stack.run_id,
            robot=stack.settings.robot,
            operator="tester",
        )
    )


async def until(pilot: Pilot, predicate: Callable[[], Any], what: str, timeout: float = 90.0):
    """Let the app run until ``predicate()`` is truthy; return its value."""
    deadline = time.monotonic() + timeout
    while not (value := predicate()):
        if not pilot.app.is_running:
            raise AssertionError(f"the app stopped while waiting for {what}")
        if time.monotonic() > deadline:
            app = pilot.app
            seen = "\n".join(list(app.event_log.texts)[-8:])
            raise AssertionError(
                f"timed out after {timeout:g} s waiting for {what}; note: {app.operator.note!r}; "
                f"last log lines:\n{seen}"
            )
        await pilot.pause(0.05)
    return value


async def hold_h(pilot: Pilot, predicate: Callable[[], Any], what: str, timeout: float = 30.0):
    """Hold the presence key (an event every 0.1 s, as a terminal repeats a held key; not
    ``pilot.press``, which waits for the whole process to idle, up to 2 s a key) until
    ``predicate()`` is truthy; return its value."""
    deadline = time.monotonic() + timeout
    while not (value := predicate()):
        if time.monotonic() > deadline:
            raise AssertionError(
                f"timed out holding h for {what}; note: {pilot.app.operator.note!r}"
            )
        pilot.app.simulate_key("h")
        await pilot.pause(0.1)
    return value


def plain(app: DualsimApp, selector: str) -> str:
    widget = app.query_one(selector)
    if isinstance(widget, Figure):
        return "\n".join([widget.title, *widget.rows])
    content = widget.content
    return Text.from_markup(content).plain if isinstance(content, str) else str(content)


def log_text(app: DualsimApp) -> str:
    return "\n".join(app.event_log.texts)


def validated(app: DualsimApp) -> str:
    """A candidate validated at a speed the stack's bridge may run (its maximum is 0.4)."""
    return next(
        (c for c, v in app.candidates.views.items() if any(s <= 0.4 for s in v.validated_speeds())),
        "",
    )


async def joint_travel(pilot: Pilot, robot: Any, seconds: float) -> float:
    """The largest change of any measured joint angle over ``seconds`` (rad)."""
    first = list(robot.state.joints)
    await pilot.pause(seconds)
    return max(abs(a - b) for a, b in zip(first, robot.state.joints, strict=True))


def ended(app: DualsimApp, execution: str) -> bool:
    o = app.robots.outcomes.get(execution)
    return o is not None and o.final


async def select(pilot: Pilot, app: DualsimApp, cid: str) -> None:
    await pilot.press("2")
    table = app.query_one("#candidates", DataTable)
    await until(pilot, lambda: cid in table.rows, f"{cid} in the table")
    table.move_cursor(row=table.get_row_index(cid))
    await until(pilot, lambda: app.query_one("GateView").selected == cid, f"{cid} selected")


async def ready(pilot: Pilot, app: DualsimApp) -> str:
    """Wait for the run, the robot and a validated candidate; return its id."""
    await until(pilot, lambda: app.run_picture.history, "the run's progress")
    robot = app.robots.robots
    await until(pilot, lambda: "mock" in robot and robot["mock"].state, "the robot's state")
    return await until(pilot, lambda: validated(app), "a validated candidate", timeout=180)


async def execute(pilot: Pilot, app: DualsimApp, cid: str) -> str:
    """Press e on ``cid``; return the execution the bridge accepted."""
    before = list(app.operator.ours)
    await select(pilot, app, cid)
    await pilot.press("e")
    return await until(
        pilot,
        lambda: next((e for e in app.operator.ours if e not in before), ""),
        "the bridge to accept",
        timeout=30,
    )


async def test_views_fill_from_the_live_stack(stack):
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        await ready(pilot, app)
        workers = app.query_one("#workers", DataTable)
        # a primary and a validation worker (the validator may join a moment later)
        await until(pilot, lambda: workers.row_count >= 2, "both pools in the worker table")
        summary = plain(app, "#run-summary")
        assert "Run demo" in summary and "PyBullet primary" in summary
        assert "generations" in summary and "eval/s" in summary
        await pilot.press("2")
        table = app.query_one("#candidates", DataTable)
        assert table.row_count == len(app.candidates.views) > 0
        assert "generation" in plain(app, "#candidate-detail")
        await pilot.press("3")
        await until(pilot, lambda: "NAOqi connected" in plain(app, "#robot-summary"), "robot")
        assert "standing" in plain(app, "#robot-summary")
        assert any(0x2800 < ord(ch) < 0x2900 for ch in plain(app, "#figure-side"))
        assert "LKneePitch" in plain(app, "#joints")
        assert "run demo" in plain(app, "#topbar") and "mock (mock)" in plain(app, "#topbar")


async def test_approve_execute_on_the_mock_robot_and_see_the_outcome(stack):
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        cid = await ready(pilot, app)
        execution = await execute(pilot, app, cid)
        assert app.query_one("#views").active == "robot"
        await until(
            pilot,
            lambda: "♥" in plain(app, "#robot-controls") or ended(app, execution),
            "the heartbeat shown",
        )
        outcome = await until(
            pilot,
            lambda: (o := app.robots.outcomes.get(execution)) and o.final and o,
            "the outcome",
            timeout=60,
        )
        # Any end is shown with the bridge's reason (under heavy load the bridge may abort).
        assert f"Execution {execution}: {outcome.state}" in plain(app, "#robot-controls")
        assert outcome.reason in plain(app, "#robot-controls")
        assert not app.operator.link.heart.holding  # the heartbeat stopped with the execution
        await until(
            pilot,
            lambda: any(x.id == execution for x in app.candidates.views[cid].executions),
            "the evolver to record the outcome",
        )
        await pilot.press("2")
        assert f"Execution {execution}" in plain(app, "#candidate-detail")
        assert f"execution {execution} of {cid} on mock: {outcome.state}" in log_text(app)


async def test_estop_from_another_view_stops_the_mock_robot(stack):
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        cid = await ready(pilot, app)
        robot = app.robots.robots["mock"]
        for _ in range(3):  # a motion the bridge ends by itself first cannot be stopped
            execution = await execute(pilot, app, cid)
            await until(
                pilot,
                lambda e=execution: ended(app, e) or robot.state.progress > 0.2,
                "the motion",
            )
            if not ended(app, execution):
                break
        moving = await joint_travel(pilot, robot, 0.5)
        await pilot.press("4")  # the e-stop works from every view
        await pilot.press("space")
        outcome = await until(
            pilot,
            lambda: (o := app.robots.outcomes.get(execution)) and o.final and o,
            "the abort",
            timeout=10,
        )
        assert outcome.state == "aborted" and "e-stop" in outcome.reason, outcome
        acked = await until(
            pilot,
            lambda: re.search(r"E-STOP acknowledged by mock.* in (\d+) ms", log_text(app)),
            "the acknowledgement",
        )
        # Key to the bridge's ack, a safety bound far above what it takes (20-30 ms here,
        # also on a loaded machine). How soon the abort reaches the screen is not bounded
        # here: a loaded CI machine once took 2.03 s; the robot's standstill below is what
        # counts, and the bridge's own tests hold the bridge to its standstill bound.
        assert int(acked.group(1)) < 500, acked.group(0)
        # The robot holds still: after 0.5 s for the joints to settle (gravity, servo give,
        # gear play: nothing drives them; a loaded machine saw 0.06 rad in the first 0.2 s),
        # they move over half a second far less than in half a second of the motion.
        await pilot.pause(0.5)
        still = await joint_travel(pilot, robot, 0.5)
        assert still < max(0.05, 0.5 * moving), (
            f"a joint moved {still:.3f} rad in 0.5 s after the e-stop ({moving:.3f} before)"
        )
        assert not robot.state.busy and not app.operator.link.heart.holding
        assert "E-STOP sent" in log_text(app)
        # Latched: the next execution is refused until the operator resets it (asked).
        await until(pilot, lambda: "E-STOP LATCHED" in plain(app, "#topbar"), "the latch shown")
        await select(pilot, app, cid)
        await pilot.press("e")
        await until(pilot, lambda: "Refused by mock (estop)" in app.operator.note, "the refusal")
        await pilot.press("3", "ctrl+r")
        await until(pilot, lambda: isinstance(app.screen, ConfirmNao), "the reset question")
        await pilot.press("y")
        await until(pilot, lambda: "e-stop reset" in app.operator.note, "the reset confirmed")
        await until(pilot, lambda: not robot.state.estop, "the latch released")
        assert "E-STOP LATCHED" not in plain(app, "#topbar")


async def test_only_validated_speeds_within_the_bridge_are_offered_and_a_refusal_shows_why(stack):
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        cid = await ready(pilot, app)
        await select(pilot, app, cid)
        offered = app.candidates.views[cid].validated_speeds()
        within = [s for s in offered if s <= 0.4]  # the bridge's maximum, below the gate's 0.5
        seen = {app.speed}
        for key in ("plus",) * 4 + ("minus",) * 4:
            await pilot.press(key)
            seen.add(app.speed)
        assert seen == set(within)  # the keys step through the validated speeds only
        await pilot.press("3")
        controls = plain(app, "#robot-controls")
        assert "max 0.4," in controls
        assert f"offered: {', '.join(f'{s:g}' for s in within)}" in controls
        app.speed = 0.3  # as if started with --speed 0.3: the gate validated no such speed
        await pilot.press("2")
        await pilot.press("e")
        await until(pilot, lambda: "not validated at speed 0.3" in app.operator.note, "the refusal")
        assert (
            not app.operator.link.heart.holding and cid not in app.operator.tickets
        )  # nothing asked of the gate
        app.speed = within[0]
        with naoqi_service(stack, "ALMotion") as motion:
            motion.setStiffnesses("HeadYaw", 0.3)  # a weak joint: the bridge must refuse
            try:
                robot = app.robots.robots["mock"]
                await until(pilot, lambda: robot.state.stiffness[0] < 0.5, "the weak joint")
                await pilot.press("2")
                await pilot.press("e")
                reason = "HeadYaw has stiffness 0.30: wake the robot up first"
                await until(pilot, lambda: reason in app.operator.note, "the refusal")
            finally:
                motion.setStiffnesses("HeadYaw", 1.0)
        await pilot.press("3")
        assert "Refused by mock (robot)" in plain(app, "#robot-controls")
        assert reason in plain(app, "#robot-controls")
        assert reason in log_text(app)
        assert not app.operator.link.heart.holding  # no heartbeat for a refused execution


async def test_a_fall_is_shown_refused_and_one_key_stands_the_robot_up_for_the_next_run(stack):
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        cid = await ready(pilot, app)
        await pilot.press("3")
        naoqi = qi.Session()
        naoqi.connect(stack.naoqi_url)
        try:
            naoqi.service("ALMotion").setStiffnesses("Body", 0.0)  # it collapses
            robot = app.robots.robots["mock"]
            await until(pilot, lambda: robot.state.fallen, "the fall", timeout=20)
            await until(pilot, lambda: "FALLEN" in plain(app, "#topbar"), "the top bar")
            assert "FALLEN — press u to stand up" in plain(app, "#robot-summary")
            assert app.query_one("#figure-front").has_class("fallen")
            assert "robot mock is down" in log_text(app)
            await select(pilot, app, cid)
            await pilot.press("e")
            await until(
                pilot, lambda: "Refused by mock (robot)" in app.operator.note, "the refusal"
            )
            assert "the robot is down" in app.operator.note
        finally:
            naoqi.close()
        await pilot.press("u")
        await until(
            pilot, lambda: "StandInit reached" in app.operator.note, "the stand-up", timeout=40
        )
        await until(pilot, lambda: not robot.state.fallen, "the robot up again", timeout=20)
        await until(pilot, lambda: "robot mock is up again" in log_text(app), "the log")
        assert not app.operator.link.heart.holding  # the heartbeat ended with the posture command
        execution = await execute(pilot, app, cid)  # and the next validated run goes
        await until(pilot, lambda: ended(app, execution), "the end", timeout=60)


async def test_reject_and_revalidate_keys(stack):
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        await ready(pilot, app)
        cid = await until(
            pilot,
            lambda: (
                next(
                    (
                        c
                        for c, v in app.candidates.views.items()
                        if v.state in ("marginal", "unstable")
                    ),
                    "",
                )
                or next((c for c, v in app.candidates.views.items() if c != validated(app)), "")
            ),
            "a second candidate",
        )
        await select(pilot, app, cid)
        await pilot.press("x")
        await until(pilot, lambda: app.screen.__class__.__name__ == "RejectReason", "the dialog")
        await pilot.press("space")  # the e-stop works in a dialog too
        await until(pilot, lambda: "E-STOP" in app.operator.note, "the e-stop")
        await pilot.press("enter")
        views = app.candidates.views
        await until(pilot, lambda: views[cid].state == "rejected", "the rejection")
        await pilot.press("v")

        def revalidated() -> bool:
            """The log, not a poll of the state, sees the transient 'validating': it may last
            less than one poll under load."""
            text = log_text(app)
            again = text.rfind(f"{cid} rejected -> validating")
            return -1 < again < text.rfind(f"{cid} validating -> ")

        await until(pilot, revalidated, "re-validation and its new verdict")
        assert views[cid].state == views[cid].verdict != "rejected"


def run_status(session: zenoh.Session) -> Status | None:
    replies = list(session.get(RUN_STATUS.build(run="demo"), timeout=10))
    return Status.decode(replies[0].ok.payload.to_bytes()) if replies else None


async def test_a_console_started_late_catches_up(stack, peer_session):
    """The console starts once the run has ended (whatever ran before this test), and
    shows its whole past: history, candidates and their transitions, outcomes."""
    wait_for(
        lambda: (s := run_status(peer_session)) is not None and s.state == "finished",
        "the run's end",
        300,
    )
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        await ready(pilot, app)
        await until(pilot, lambda: app.run_picture.state == "finished", "the run's state")
        (status,) = [
            Status.decode(r.ok.payload.to_bytes())
            for r in peer_session.get(RUN_STATUS.build(run="demo"), timeout=10)
        ]
        await until(
            pilot,
            lambda: len(app.run_picture.history) == len(status.history),
            "the whole history",
        )
        (reply,) = list(
            peer_session.get(
                RUN_GATE.build(run="demo", verb="list"), payload=GateRequest("list").encode()
            )
        )
        listed = {
            c["id"] for c in GateReply.decode(reply.ok.payload.to_bytes()).to_dict()["candidates"]
        }
        await until(pilot, lambda: set(app.candidates.views) == listed, "every candidate")
        assert "evolved -> validating: " in log_text(app), "the gate's past is not in the log"
        outcomes = {
            Outcome.decode(r.ok.payload.to_bytes()).execution
            for r in peer_session.get(ROBOT_OUTCOME.wildcard(), timeout=10)
        }
        await until(pilot, lambda: outcomes <= set(app.robots.outcomes), "the past outcomes")


async def test_a_worker_leaving_is_logged(stack):
    """A worker of the test's own joins the run's pool and is killed -9 (the demo's own
    worker keeps the run going for the other tests, in any order)."""
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        await ready(pilot, app)
        visitor = subprocess.Popen(
            [
                *(sys.executable, "-m", "sims.worker", "--engine", "bullet"),
                *("--id", "test-visitor", "-e", stack.evolver_endpoint, "--exit-with-parent"),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            await until(pilot, lambda: "test-visitor" in app.engines, "the visitor's token")
            visitor.kill()
            visitor.wait(10)
            await until(pilot, lambda: "bullet worker test-visitor left" in log_text(app), "log")
        finally:
            visitor.kill()
            visitor.wait(10)
        assert "demo-local-0" in app.engines


async def test_nothing_running_is_shown_not_crashed_on(endpoint):
    app = make_app(ConsoleOptions(zenoh=loopback(endpoint), operator="tester"))
    async with app.run_test(size=SIZE) as pilot:
        await until(pilot, lambda: "No evolver" in plain(app, "#run-summary"), "no evolver")
        assert "no evolver" in plain(app, "#topbar") and "no bridge" in plain(app, "#topbar")
        await pilot.press("3")
        assert "No bridge" in plain(app, "#robot-summary")
        await pilot.press("e", "a", "x", "v")  # nothing selected: said, not done
        await pilot.press("space")
        await until(
            pilot, lambda: "no bridge acknowledged" in app.operator.note, "the unanswered e-stop"
        )
        assert "E-STOP sent" in log_text(app)


@pytest.fixture
def peer_session(stack: DemoStack) -> Iterator[zenoh.Session]:
    with zenoh.open(stack.zenoh_options(listen=False).apply(zenoh.Config)) as s:
        yield s


def loopback(endpoint: str) -> ZenohOptions:
    return ZenohOptions(
        None,
        (
            ("mode", '"peer"'),
            ("connect/endpoints", f'["{endpoint}"]'),
            ("scouting/multicast/enabled", "false"),
        ),
    )


@contextlib.contextmanager
def another_bridge(
    stack: DemoStack, endpoint: str, robot: str, *args: str, naoqi: str = ""
) -> Iterator[str]:
    """A second bridge, named ``robot``, on the stack's mock robot (or the one at
    ``naoqi``), with its own state folder, listening on ``endpoint``."""
    key = stack.db.with_name(stack.db.name + ".ticket-key")
    state = stack.folder / robot
    state.mkdir(exist_ok=True)
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "nao_bridge.cli", "--naoqi", naoqi or stack.naoqi_url),
            *("--robot", robot, "--ticket-key", str(key), "--state-dir", str(state)),
            *("--heartbeat-timeout", "3"),
            *("-l", endpoint, "-e", stack.evolver_endpoint, *args),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        yield endpoint
    finally:
        proc.terminate()
        proc.wait(20)


@contextlib.contextmanager
def another_mock(*args: str) -> Iterator[str]:
    """A mock robot of its own (its falls and the heat of its stand-ups stay with it):
    its NAOqi URL."""
    naoqi = f"tcp://127.0.0.1:{free_port()}"
    mock = subprocess.Popen(
        [sys.executable, "-m", "sims.mock_robot.cli", "--naoqi", naoqi, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        yield naoqi
    finally:
        mock.terminate()
        mock.wait(20)


def robot_console(
    stack: DemoStack, bridge_endpoint: str, robot: str, *more: str, **options: Any
) -> DualsimApp:
    """A console on the stack's evolver and the bridge at ``bridge_endpoint`` (and those
    at ``more``), targeting ``robot``."""
    bridges = [bridge_endpoint, *more]
    zenoh_options = ZenohOptions(
        None,
        (
            ("mode", '"peer"'),
            ("connect/endpoints", json.dumps([stack.evolver_endpoint, *bridges])),
            ("scouting/multicast/enabled", "false"),
        ),
    )
    return make_app(ConsoleOptions(zenoh=zenoh_options, run="demo", robot=robot, **options))


@pytest.fixture
def nao_bridge(stack: DemoStack, endpoint: str) -> Iterator[str]:
    """A second mock robot that answers as a NAO does (``--as-nao``), and a bridge on it
    that therefore drives a real NAO (``--target nao``: the bridge asks the robot)."""
    with (
        another_mock("--as-nao") as naoqi,
        another_bridge(stack, endpoint, "nao1", "--target", "nao", naoqi=naoqi) as bridge,
    ):
        yield bridge


async def test_a_real_nao_target_asks_for_confirmation(stack, nao_bridge):
    # A key press counts as long as the NAO bridge's dead-man waits: a loaded machine
    # handles key events seconds apart.
    app = robot_console(stack, nao_bridge, "nao1", hold_window_s=3.0)
    async with app.run_test(size=SIZE) as pilot:
        robots = app.robots.robots
        await until(pilot, lambda: "nao1" in robots and robots["nao1"].state, "the NAO")
        cid = await until(pilot, lambda: validated(app), "a validated candidate")
        await pilot.press("3")
        assert "REAL NAO" in plain(app, "#robot-controls")
        await select(pilot, app, cid)
        await pilot.press("e")
        await until(pilot, lambda: isinstance(app.screen, ConfirmNao), "the question")
        await pilot.press("n")
        await until(pilot, lambda: not isinstance(app.screen, ConfirmNao), "the answer")
        await pilot.pause(0.5)
        assert not app.operator.ours and "approved for nao" not in log_text(app)
        before = list(app.operator.ours)
        await pilot.press("e")
        await until(pilot, lambda: isinstance(app.screen, ConfirmNao), "the question again")
        await pilot.press("y")
        await until(pilot, lambda: "Hold h to run" in app.operator.note, "the hold-to-run prompt")
        execution = await hold_h(
            pilot,
            lambda: next((e for e in app.operator.ours if e not in before), ""),
            "the NAO bridge to accept",
        )
        assert f"nao1 runs {cid} at speed 0.25 as {execution}" in log_text(app)
        await hold_h(pilot, lambda: ended(app, execution), "the end", timeout=60)
        # A NAO measures no ball: the console asks how far it went, the play then counts.
        outcome = app.robots.outcomes[execution]
        assert (outcome.state, outcome.summary.ball_m) == ("transferred", None), outcome.reason
        await until(pilot, lambda: isinstance(app.screen, BallTravel), "the question")
        await pilot.press("0", ".", "7", "enter")
        await until(pilot, lambda: f"0.70 m recorded for execution {execution}" in log_text(app),
                    "the measurement stored")  # fmt: skip
        await pilot.press("s")
        counted = await until(
            pilot, lambda: (a := app.suggestions.get("nao1")) and a.reply, "the suggestion"
        )
        assert counted.plays >= 1 and counted.best_measured_m >= 0.7


async def test_quitting_during_an_execution_stops_the_robot(stack, peer_session):
    app = console(stack)
    async with app.run_test(size=SIZE) as pilot:
        cid = await ready(pilot, app)
        execution = await execute(pilot, app, cid)
        await pilot.press("q")
    outcomes = [
        Outcome.decode(r.ok.payload.to_bytes())
        for r in peer_session.get(ROBOT_OUTCOME.build(robot="mock", execution=execution))
    ]
    assert outcomes and outcomes[-1].state == "aborted"
    assert "console quit" in outcomes[-1].reason or "heartbeat" in outcomes[-1].reason


@pytest.fixture
def falls_robot(stack: DemoStack, endpoint: str) -> Iterator[tuple[str, str]]:
    """A mock robot of its own and a bridge on it with no fall on record:
    (bridge endpoint, NAOqi URL)."""
    limit = ("--max-falls-per-hour", str(FALL_LIMIT))
    with (
        another_mock() as naoqi,
        another_bridge(stack, endpoint, "falls", "--target", "mock", *limit, naoqi=naoqi) as b,
    ):
        yield b, naoqi


async def test_falls_past_the_bridges_limit_refuse_executions_and_the_console_says_why(
    stack, falls_robot
):
    """On a robot and bridge of their own: it then refuses executions for the hour."""
    falls_bridge, naoqi = falls_robot
    app = robot_console(stack, falls_bridge, "falls")
    async with app.run_test(size=SIZE) as pilot:
        robot = app.robots.robots
        await until(pilot, lambda: "falls" in robot and robot["falls"].state, "the bridge")
        for _ in range(FALL_LIMIT):  # the robot collapses, is stood up, collapses again, ...
            with (
                naoqi_service(naoqi, "ALMotion") as motion,
                naoqi_service(naoqi, "ALMemory") as m,
            ):
                motion.setStiffnesses("Body", 0.0)
                wait_for(lambda m=m: m.getData("robotHasFallen"), "the fall", 20.0)
                await until(pilot, lambda: robot["falls"].state.fallen, "the bridge to see it")
            with naoqi_service(naoqi, "ALRobotPosture") as posture:
                posture.goToPosture("StandInit", 1.0)
            await until(pilot, lambda: not robot["falls"].state.fallen, "the robot up again")
        cid = await until(pilot, lambda: validated(app), "a validated candidate", timeout=180)
        await pilot.press("3")
        state = robot["falls"]
        await until(pilot, lambda: state.state.falls_last_hour >= FALL_LIMIT, "the falls counted")
        summary = plain(app, "#robot-summary")
        assert "Health: hottest motor" in summary and "falls in the last hour" in summary
        assert f"executions refused: the robot fell {state.state.falls_last_hour} times" in summary
        await select(pilot, app, cid)
        await pilot.press("e")
        await until(pilot, lambda: "Refused by falls (health)" in app.operator.note, "the refusal")
        assert f"in the last hour (limit {FALL_LIMIT})" in app.operator.note
        assert "check it and its floor" in log_text(app)


@contextlib.contextmanager
def own_robot(stack: DemoStack, endpoint: str, name: str, *mock: str) -> Iterator[str]:
    """A mock robot (started with the flags ``mock``) and a bridge of their own (no other
    test's plays count there; the stack's bridge's maximum speed): the bridge's endpoint."""
    with (
        another_mock(*mock) as naoqi,
        another_bridge(
            stack, endpoint, name, "--target", "mock", "--max-speed", "0.4", naoqi=naoqi
        ) as bridge,
    ):
        yield bridge


async def own_robot_ready(pilot: Pilot, app: DualsimApp, name: str) -> None:
    robot = app.robots.robots
    await until(pilot, lambda: name in robot and robot[name].state, "the bridge")
    await until(pilot, lambda: validated(app), "a validated candidate", timeout=180)


async def test_the_robot_view_suggests_a_kick_plays_it_and_counts_the_play(stack, endpoint):
    """On a robot and bridge of their own (no other test's plays count there): s asks the
    evolver for the robot's next play, p plays it (ticketed as any execution), and once
    the evolver has stored it the suggestion counts it, with the ball the mock measured."""
    with own_robot(stack, endpoint, "adapt") as bridge:
        app = robot_console(stack, bridge, "adapt", operator="tester")
        async with app.run_test(size=SIZE) as pilot:
            await own_robot_ready(pilot, app, "adapt")
            await pilot.press("3")
            await pilot.press("p")  # nothing asked yet: nothing to play
            assert "No suggestion to play for adapt: ask for one first (s)" in plain(
                app, "#robot-controls"
            )
            assert not app.operator.ours
            await pilot.press("s")
            first = await until(
                pilot, lambda: (a := app.suggestions.get("adapt")) and a.reply, "a suggestion"
            )
            assert (first.plays, first.stop, first.speed) == (0, False, 0.25)
            shown = plain(app, "#robot-controls")
            assert "Adaptation (s asks, p plays, A auto): adapt at speed 0.25: 0 plays" in shown
            assert f"play {first.candidate}" in shown
            before = list(app.operator.ours)
            await pilot.press("p")
            execution = await until(
                pilot, lambda: next((e for e in app.operator.ours if e not in before), ""), "go"
            )
            outcome = await until(
                pilot,
                lambda: (o := app.robots.outcomes.get(execution)) and o.final and o,
                "the outcome",
                timeout=60,
            )
            assert outcome.candidate == first.candidate and outcome.speed == 0.25
            assert outcome.state in ("transferred", "fell"), outcome.reason
            after = await until(
                pilot,
                lambda: (a := app.suggestions["adapt"].reply) and a.plays == 1 and a,
                "the play counted",
            )
            assert after.best_measured_m == (
                None if outcome.state == "fell" else pytest.approx(outcome.summary.ball_m)
            )
            assert "adapt at speed 0.25: 1 play," in plain(app, "#robot-controls")


async def test_auto_mode_ends_at_once_on_an_estop_and_otherwise_plays_to_the_stop_rule(
    stack, endpoint
):
    """On a robot of its own: A plays the robot's suggestions one after another, each
    ticketed; the e-stop ends auto mode on the key, and nothing more goes out; started
    again (the e-stop reset), it plays until the stop rule (or a fall) ends it."""
    with own_robot(stack, endpoint, "auto") as bridge:
        app = robot_console(stack, bridge, "auto", operator="tester")
        async with app.run_test(size=SIZE) as pilot:
            robot = app.robots.robots
            await own_robot_ready(pilot, app, "auto")
            await pilot.press("3", "A")
            first = await until(
                pilot,
                lambda: robot["auto"].state.progress > 0.05 and app.operator.running_ours(),
                "the first play under way",
                timeout=60,
            )
            assert "AUTO · auto at speed 0.25" in plain(app, "#robot-controls")
            await pilot.press("space")
            assert app.auto is None  # on the key, before any reply
            assert "auto mode on auto ended: the e-stop" in log_text(app)
            (execution,) = first
            aborted = await until(
                pilot,
                lambda: (o := app.robots.outcomes.get(execution)) and o.final and o,
                "the abort",
                timeout=10,
            )
            assert aborted.state == "aborted" and "e-stop" in aborted.reason
            await pilot.pause(2.0)
            assert app.operator.ours == [execution]  # nothing more went out
            await pilot.press("ctrl+r")
            await until(pilot, lambda: isinstance(app.screen, ConfirmNao), "the reset question")
            await pilot.press("y")
            await until(pilot, lambda: not robot["auto"].state.estop, "the latch released")

            await pilot.press("A")
            said = await until(
                pilot,
                lambda: log_text(app).count("auto mode on auto ended: ") == 2 and log_text(app),
                "auto mode to end by itself",
                timeout=300,
            )
            why = said.rsplit("auto mode on auto ended: ", 1)[1].split("\n", 1)[0]
            assert why.startswith("the stop rule: ") or " fell" in why, why
            plays = app.operator.ours[1:]
            assert plays and not app.operator.running_ours()
            outcomes = [app.robots.outcomes[e] for e in plays]
            assert all(o.final and o.ticket for o in outcomes)  # each one ticketed
            assert all(o.state == "transferred" for o in outcomes[:-1])
            counted = app.suggestions["auto"].reply
            assert counted is not None and counted.plays == len(plays)


async def test_two_robots_on_two_realities_each_learn_from_their_own_plays(
    stack, endpoint, endpoint2
):
    """The paper's "multiple robots": two mocks on two unseen realities, each behind its
    own bridge, one console. A play on one counts for its own suggestion and opens its
    own ramp's next step; the other's search and ramp stay where they were."""
    unseen = Path(__file__).parents[1] / "data" / "unseen-realities"
    left_reality = ("--reality", str(unseen / "robot-after-a-knee-repair.toml"))
    right_reality = ("--reality", str(unseen / "rookie-v6-on-a-school-gym-floor.toml"))
    with (
        own_robot(stack, endpoint, "left", *left_reality) as left,
        own_robot(stack, endpoint2, "right", *right_reality) as right,
    ):
        app = robot_console(stack, left, "left", right, operator="tester")
        async with app.run_test(size=SIZE) as pilot:
            await own_robot_ready(pilot, app, "left")
            await own_robot_ready(pilot, app, "right")
            await pilot.press("3", "s")
            first = await until(
                pilot, lambda: (a := app.suggestions.get("left")) and a.reply, "left's suggestion"
            )
            await pilot.press("p")
            execution = await until(pilot, lambda: next(iter(app.operator.ours), ""), "go")
            outcome = await until(
                pilot,
                lambda: (o := app.robots.outcomes.get(execution)) and o.final and o,
                "the outcome",
                timeout=60,
            )
            assert (outcome.robot, outcome.candidate) == ("left", first.candidate)
            assert outcome.state in ("transferred", "fell"), outcome.reason
            await until(
                pilot, lambda: app.suggestions["left"].reply.plays == 1, "left's play counted"
            )
            while app.target != "right":
                await pilot.press("t")
            await pilot.press("s")
            other = await until(
                pilot, lambda: (a := app.suggestions.get("right")) and a.reply, "right's"
            )
            assert other.plays == 0 and not other.stop and other.best_measured_m is None
            view = app.candidates.views[first.candidate]
            steps = app.run_picture.ramp
            right_ramp = view.ramp_position(steps, "right")
            left_ramp = view.ramp_position(steps, "left")
            assert right_ramp is not None and right_ramp.at == 0  # its first step only
            assert left_ramp is not None
            assert left_ramp.at == (1 if outcome.state == "transferred" else 0), left_ramp
