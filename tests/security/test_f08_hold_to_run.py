"""Finding 8: the dead-man was a console-alive watchdog, heartbeats flowing while the
console's event loop ran whether or not a person was there. On a real NAO the robot must
move only while the operator holds the presence key (hold-to-run, :mod:`tui.presence`).

End to end: the real console under Textual's pilot, a real ``dualsim-bridge`` that says it
drives a NAO, on the mock robot (its own process) over qi. The operator presses e and
answers yes, as before; then either holds h (a key event every 0.1 s, slower than any
terminal's auto-repeat) or does not. The plain objects are tried on their own too
(their new names imported in the tests, so the end-to-end ones run on older code).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
from rich.text import Text
from textual.pilot import Pilot
from textual.widgets import DataTable

from models.errors import InputError
from models.wire.candidates import CandidateView
from models.wire.codec import Fields
from models.wire.keys import ROBOT_HEARTBEAT
from runtime.zenoh_cli import ZenohOptions, free_endpoint
from tools.doubles.motions import arm_swing
from tools.doubles.robot_stack import RobotStack
from tui.cli import DualsimApp, make_app
from tui.dialogs import ConfirmNao
from tui.heartbeat import Heartbeats
from tui.messages import CandidatesListed
from tui.options import ConsoleOptions, parse
from tui.views.robot import Controls, controls

ROBOT, CID, SPEED = "nao1", "cand-1", 0.25
MOTION = arm_swing()  # moves the arms fast and cannot fall
#: A key press counts 3 s and the bridge's dead-man waits 5 s: a loaded test machine
#: (load 18-25 on 2 cores seen) handles the console's key events up to 1.3 s apart and
#: once stalled its heartbeat 3 s. 4 s of motion time at 0.25, 16 s of wall time: long
#: enough to let go part way.
WINDOW_S, TIMEOUT_S = 3.0, 5.0
BRIDGE_ENDPOINT = free_endpoint()
BRIDGE = (
    *("--target", "nao"),
    *("--heartbeat-timeout", str(TIMEOUT_S), "-l", BRIDGE_ENDPOINT),
)
SIZE = (120, 36)


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RobotStack]:
    with RobotStack(
        tmp_path_factory.mktemp("f08"),
        robot=ROBOT,
        bridge_args=BRIDGE,
        mock_process=True,
        as_nao=True,
        episode_s=4.0,
        settle_s=0.3,
    ) as s:
        yield s


@pytest.fixture
def robot(stack: RobotStack) -> RobotStack:
    stack.reset_robot()
    return stack


def candidate() -> CandidateView:
    """The candidate as the gate lists it: validated at 0.25."""
    speed = {"speed": SPEED, "verdict": "validated", "reason": "no falls",
             "reference_fitness": 800.0, "predicted_ball_dx": 0.5}  # fmt: skip
    data = {"id": CID, "state": "validated", "verdict": "validated", "reason": "no falls",
            "generation": 1, "fitness": 900.0, "genome": "0" * 104,
            "motion_hash": MOTION.content_hash(), "speeds": [speed], "trials": [],
            "executions": [], "history": []}  # fmt: skip
    return CandidateView.from_fields(Fields(data, "candidate"))


def console(stack: RobotStack) -> DualsimApp:
    options = ZenohOptions(
        None,
        (
            ("mode", '"peer"'),
            ("connect/endpoints", json.dumps([stack.endpoint, BRIDGE_ENDPOINT])),
            ("scouting/multicast/enabled", "false"),
        ),
    )
    app = make_app(
        ConsoleOptions(zenoh=options, robot=ROBOT, operator="tester", hold_window_s=WINDOW_S)
    )
    # An approval the gate gave earlier: the console holds its ticket (no evolver here).
    ticket = stack.ticket(MOTION, SPEED, target="nao", robot=ROBOT)
    app.operator.tickets[CID] = (ticket, MOTION)
    return app


async def until(
    pilot: Pilot, predicate: Callable[[], Any], what: str, timeout: float = 30.0, key: str = ""
):
    """Let the app run (with ``key`` every 0.1 s, as a terminal repeats a held key, slower
    than any does) until ``predicate()`` is truthy; return its value. The key goes in as
    the terminal's would, an event for the app: the pilot's ``press`` waits for the whole
    process to idle, up to 2 s a key here (Zenoh's and the console's threads run on)."""
    deadline = time.monotonic() + timeout
    while not (value := predicate()):
        if time.monotonic() > deadline:
            log = "\n".join(list(pilot.app.event_log.texts)[-8:])
            raise AssertionError(
                f"timed out waiting for {what}; note {pilot.app.operator.note!r}\n{log}"
            )
        if key:
            pilot.app.simulate_key(key)
        await pilot.pause(0.1 if key else 0.05)
    return value


async def holding(pilot: Pilot, predicate: Callable[[], Any], what: str, timeout: float = 30.0):
    """Hold h until ``predicate()``; return its value."""
    return await until(pilot, predicate, f"{what} (holding h)", timeout, key="h")


def plain(app: DualsimApp, selector: str) -> str:
    content = app.query_one(selector).content
    return Text.from_markup(content).plain if isinstance(content, str) else str(content)


async def execute_on_the_nao(pilot: Pilot, app: DualsimApp) -> None:
    """Select the candidate, press e, answer yes: what an operator does before moving."""
    robots = app.robots.robots
    await until(pilot, lambda: ROBOT in robots and robots[ROBOT].state, "the NAO's state")
    app.post_message(CandidatesListed([candidate()]))
    await pilot.press("2")
    table = app.query_one("#candidates", DataTable)
    await until(pilot, lambda: CID in table.rows, "the candidate in the table")
    table.move_cursor(row=table.get_row_index(CID))
    await until(pilot, lambda: app.gate_view.selected == CID, "the candidate selected")
    await pilot.press("e")
    await until(pilot, lambda: isinstance(app.screen, ConfirmNao), "the NAO question")
    await pilot.press("y")


def running(app: DualsimApp, stack: RobotStack) -> str:
    """The execution the NAO's bridge accepted, once it has played a tenth of its motion."""
    state = stack.state
    ours = app.operator.ours[-1] if app.operator.ours else ""
    ok = ours and state is not None and state.execution == ours and state.progress > 0.1
    return ours if ok else ""


def final(stack: RobotStack, execution: str) -> Any:
    done = [o for o in stack.outcomes.get(execution, []) if o.final]
    return done[-1] if done else None


@pytest.mark.asyncio
async def test_letting_go_of_h_mid_motion_aborts_it_through_the_dead_man(robot):
    app = console(robot)
    async with app.run_test(size=SIZE) as pilot:
        await execute_on_the_nao(pilot, app)
        execution = await holding(pilot, lambda: running(app, robot), "the motion to run")
        let_go = time.monotonic()  # the operator walks away; the console runs on
        outcome = await until(pilot, lambda: final(robot, execution), "the outcome", 30)
        took = time.monotonic() - let_go
        print(f"\nhold-to-run: let go, aborted after {took:.2f} s ({outcome.reason})")
        assert outcome.state == "aborted", outcome
        assert "operator heartbeat lost" in outcome.reason, outcome
        # the presence window, then the bridge's timeout: a safety bound far above them
        assert took < WINDOW_S + TIMEOUT_S + 5.0
        held = robot.commanded()
        await pilot.pause(0.3)
        assert np.array_equal(robot.commanded(), held), "the robot moved after the abort"
        assert not app.operator.link.heart.holding
        assert "h let go: the heartbeat to nao1 stopped" in "\n".join(app.event_log.texts)
        # Pressing h again does not take the stopped motion up again (nor start one).
        await pilot.press("h")
        await pilot.pause(0.3)
        assert not app.operator.link.heart.holding and not robot.state.busy


@pytest.mark.asyncio
async def test_holding_h_keeps_the_motion_going_to_its_end(robot):
    app = console(robot)
    async with app.run_test(size=SIZE) as pilot:
        await execute_on_the_nao(pilot, app)
        execution = await holding(pilot, lambda: running(app, robot), "the motion to run")
        shown = "dead-man: hold h while it moves (held"  # on the Robot view it switched to
        await holding(pilot, lambda: shown in plain(app, "#robot-controls"), "the indicator")
        outcome = await holding(pilot, lambda: final(robot, execution), "its end", 40)
        log = "\n".join(list(app.event_log.texts)[-6:])
        assert (outcome.state, outcome.reason) == ("transferred", ""), log
        assert outcome.summary.ball_m is None  # a NAO measures no ball: its operator does


@pytest.mark.asyncio
async def test_nobody_holding_h_sends_nothing_and_nothing_moves(robot):
    app = console(robot)
    commands = robot.motion_commands()
    beats: list[bytes] = []  # every heartbeat on the NAO's key, as the bridge hears them
    heard = robot.session.declare_subscriber(
        ROBOT_HEARTBEAT.build(robot=ROBOT), lambda s: beats.append(s.payload.to_bytes())
    )
    try:
        async with app.run_test(size=SIZE) as pilot:
            await execute_on_the_nao(pilot, app)
            await until(
                pilot,
                lambda: app.operator.ours or "nobody held h" in app.operator.note,
                "the execution or its refusal",
                timeout=20,
            )
            assert not app.operator.ours, "the bridge accepted an execution nobody held h for"
            assert "Did not run cand-1 on nao1: nobody held h within 10 s" in app.operator.note
            assert not app.operator.link.heart.holding and robot.motion_commands() == commands
            assert not beats, f"{len(beats)} heartbeats went out with nobody at the key"
    finally:
        heard.undeclare()


# --- the plain objects -------------------------------------------------------------------


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_confirmation_counts_for_the_window_only():
    from tui.presence import Presence

    clock = Clock()
    p = Presence(1.0, clock)
    assert not p.present()
    p.confirm()
    clock.t += 0.99
    assert p.present()
    clock.t += 0.02
    assert not p.present() and not p.wait(0.0)


def test_a_hold_that_needs_a_person_beats_only_while_one_is_there_and_stays_let_go():
    from tui.presence import Presence

    clock, lapses = Clock(), []
    heart = Heartbeats("op", lambda *_: None, lapses.append, Presence(1.0, clock))
    heart.hold(ROBOT, presence=True)
    assert heart.due() == "" and heart.waiting and heart.holding == ROBOT  # nobody yet
    heart.presence.confirm()
    assert heart.due() == ROBOT and not heart.waiting
    clock.t += 0.5
    heart.presence.confirm()  # a repeat of the held key
    clock.t += 0.9
    assert heart.due() == ROBOT
    clock.t += 0.2  # let go: no key event for over the window
    assert heart.due() == "" and heart.holding == "" and lapses == [ROBOT]
    heart.presence.confirm()  # back: the stopped hold does not resume
    assert heart.due() == "" and lapses == [ROBOT]


def test_a_mock_keeps_the_console_alive_dead_man_unless_asked_and_says_which():
    from tui.presence import needs_presence
    from tui.views.robot import Deadman

    assert needs_presence("nao", False) and needs_presence("nao", True)
    assert not needs_presence("mock", False) and needs_presence("mock", True)
    assert parse(["--hold-on-mock"]).hold_on_mock and not parse([]).hold_on_mock
    assert parse(["--hold-window", "2"]).hold_window_s == 2.0 == 2 * parse([]).hold_window_s
    with pytest.raises(InputError, match=r"--hold-window must be in \[0.5, 5\] s, got 9"):
        parse(["--hold-window", "9"])
    heart = Heartbeats("op", lambda *_: None)
    heart.hold("mock")  # a mock by default: beats with nobody at the key
    assert heart.due() == "mock" and not heart.waiting

    def shown(deadman: Deadman) -> str:
        c = Controls(ROBOT, SPEED, 0.5, None, (), False, deadman=deadman)
        return Text.from_markup(controls(None, None, c)).plain

    assert "dead-man: console alive (mock)" in shown(Deadman(False))
    assert "dead-man: hold h while it moves (held; let go" in shown(Deadman(True, present=True))
