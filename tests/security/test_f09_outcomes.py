"""Issue 27, finding 9: outcomes that cannot lie or be lost.

From outside: a bridge (or anyone on the network) puts outcomes on the outcome keys that
name another robot, or a ticket the gate never issued, or a late "running" after a fall;
and a bridge is killed with -9 after a motion ended while the evolver was away. The gate
is the real one (real SQLite store, real Zenoh); the bridge a real process on the mock.
Each negative check waits for a control outcome put after it: the gate takes outcomes in
order, so once the control is stored, the forged one has been judged.
"""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Iterator

import pytest
import zenoh
from gate_rig import SPEED, GateRig

from evolver.gate.outcome_listener import OutcomeListener
from models.gate.tickets import Ticket
from models.wire.keys import ROBOT_OUTCOME
from models.wire.robot_protocol import Accepted, Outcome
from models.wire.tracking import Summary
from tools.doubles.robot_stack import RobotStack, wait_for

KEY = bytes(range(32))


@pytest.fixture
def zen(zsession: zenoh.Session) -> zenoh.Session:
    return zsession


@pytest.fixture
def rig(zen: zenoh.Session, tmp_path) -> Iterator[GateRig]:
    with GateRig(tmp_path / "run.db", zen, KEY) as r:
        yield r


def put(
    session: zenoh.Session, rig: GateRig, on: str, execution: str, state: str, **change
) -> None:
    fields = {
        "robot": on,
        "candidate": rig.cid,
        "motion_hash": rig.motion.content_hash(),
        "target": "mock",
        "speed": SPEED,
        "ticket": "",
    } | change
    out = Outcome(
        execution=execution,
        state=state,
        progress=1.0,
        reason="",
        time=time.time(),
        summary=Summary(),
        **fields,
    )
    session.put(ROBOT_OUTCOME.build(robot=on, execution=execution), out.encode())


def stored(rig: GateRig, execution: str) -> str | None:
    with sqlite3.connect(rig.store.path) as con:
        row = con.execute("SELECT state FROM executions WHERE id = ?", (execution,)).fetchone()
    return None if row is None else row[0]


def control(session: zenoh.Session, rig: GateRig, ticket: Ticket, name: str = "control") -> None:
    """An honest outcome, put after the ones under test, and waited for."""
    execution = name
    put(session, rig, ticket.robot, execution, "aborted", ticket=ticket.nonce)
    wait_for(lambda: stored(rig, execution) == "aborted", "the control outcome", 20)


def test_an_outcome_for_robot_b_on_robot_a_s_key_is_ignored(zen, rig):
    on_b = rig.approve("robot-b")
    put(zen, rig, "robot-a", "forged", "fell", robot="robot-b", ticket=on_b.nonce)
    control(zen, rig, on_b)
    assert stored(rig, "forged") is None
    assert [e.id for e in rig.gate.candidates.executions(rig.cid)] == ["control"]


def test_an_outcome_on_a_ticket_the_gate_never_issued_is_ignored(zen, rig):
    ticket = rig.approve("robot-a")
    put(zen, rig, "robot-a", "no-ticket", "fell")
    put(zen, rig, "robot-a", "made-up", "fell", ticket="ab" * 16)
    put(zen, rig, "robot-a", "other-speed", "fell", ticket=ticket.nonce, speed=0.5)
    control(zen, rig, ticket)
    put(zen, rig, "robot-a", "second-run", "fell", ticket=ticket.nonce)  # a ticket runs once
    control(zen, rig, rig.approve("robot-b"), "control-b")
    forged = ("no-ticket", "made-up", "other-speed", "second-run")
    assert [stored(rig, e) for e in forged] == [None] * len(forged)
    assert rig.state() == "aborted"


def test_a_final_state_stays_final_and_the_ramp_stays_closed(zen, rig):
    ticket = rig.approve("robot-a")
    put(zen, rig, "robot-a", "x1", "fell", ticket=ticket.nonce)
    wait_for(lambda: rig.state() == "fell", "the fall stored", 20)
    put(zen, rig, "robot-a", "x1", "running", ticket=ticket.nonce)  # late, or replayed
    put(zen, rig, "robot-a", "x1", "transferred", ticket=ticket.nonce)
    control(zen, rig, rig.approve("robot-b"))
    assert stored(rig, "x1") == "fell"
    position = rig.gate.ramp(rig.cid, "robot-a")
    assert position is not None and not position.allows(0.5)
    # the store itself refuses to overwrite a final state
    table = rig.gate.candidates
    assert not table.put_execution("x1", rig.cid, "robot-a", "mock", SPEED, "running", {})
    assert stored(rig, "x1") == "fell"


@pytest.mark.world
def test_a_finished_outcome_survives_a_killed_bridge_until_the_evolver_stores_it(tmp_path):
    """The evolver is away when the motion ends; the bridge is then killed with -9 and
    restarted: the outcome is still there, reaches the evolver when it is back, and the
    bridge forgets it only once the evolver has acknowledged it."""
    with RobotStack(tmp_path) as zen, GateRig(tmp_path / "run.db", zen.session, zen.key) as rig:
        zen.acknowledge = False  # only the gate acknowledges here
        outbox = zen.workdir / "mock1.outcomes"
        zen.heartbeats(True)
        ticket = rig.approve("mock1")
        rig.outcomes.close()  # the evolver's listener is away from here on
        reply = zen.execute(rig.motion, SPEED, ticket=ticket)
        assert isinstance(reply, Accepted), reply
        ended = zen.final_outcome(reply.execution)
        wait_for(lambda: (outbox / f"{reply.execution}.outcome").exists(), "the outcome on disk")
        zen.kill_bridge()
        zen.outcomes.clear()
        zen.start_bridge()
        # the restarted bridge sends it again, unasked
        zen.wait(lambda: zen.outcomes.get(reply.execution), "the outcome sent again")
        assert stored(rig, reply.execution) is None
        rig.outcomes = OutcomeListener(zen.session, rig.gate)  # the evolver is back
        wait_for(lambda: stored(rig, reply.execution) == ended.state, "the outcome stored", 30)
        wait_for(lambda: not list(outbox.glob("*.outcome")), "the bridge to forget it", 30)
