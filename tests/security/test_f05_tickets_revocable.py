"""Issue 27, finding 5: a ticket can be taken back, and it binds the playback.

From outside, as a mistaken operator or a stale console would: a ticket the gate issued is
presented to a real bridge on the mock robot after the candidate was rejected, sent back
to validation, or fell; a ticket is presented whose playback the bridge must play exactly;
a ticket that would live a day. The gate is the real one (its store a real SQLite file,
its verbs and ticket checks on real Zenoh); the robot's own motion counter says whether
anything moved.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from gate_rig import EPISODE_S, FASTER, RUN_ID, SETTLE_S, SPEED, GateRig

from models.errors import InputError
from models.runconfig import RunConfig
from models.wire.candidates import GateRequest
from models.wire.evaluation import decode_error
from models.wire.keys import ROBOT_OUTCOME, RUN_GATE
from models.wire.robot_protocol import Accepted, Outcome, Refused
from models.wire.tracking import Summary
from tools.doubles.robot_stack import RobotStack


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RobotStack]:
    with RobotStack(tmp_path_factory.mktemp("f05")) as s:
        yield s


@pytest.fixture
def rig(stack: RobotStack, tmp_path) -> Iterator[GateRig]:
    stack.heartbeats(True)
    stack.reset_robot()
    with GateRig(tmp_path / "run.db", stack.session, stack.key) as r:
        yield r


def operator(stack: RobotStack, verb: str, candidate: str) -> None:
    """The operator's verb over Zenoh, as the console or dualsim-gate sends it."""
    request = GateRequest(verb, candidate, operator="ada")
    key = RUN_GATE.build(run=RUN_ID, verb=verb)
    (reply,) = stack.session.get(key, payload=request.encode(), timeout=10)
    assert reply.ok is not None, decode_error(reply.err.payload.to_bytes())


def refused_and_still(stack: RobotStack, rig: GateRig, ticket, speed: float) -> Refused:
    before = stack.motion_commands()
    reply = stack.execute(rig.motion, speed, ticket=ticket)
    assert isinstance(reply, Refused), f"the bridge ran a ticket taken back: {reply}"
    assert stack.motion_commands() == before, "the robot was sent a motion"
    return reply


def test_approve_then_reject_then_execute_is_refused(stack, rig):
    ticket = rig.approve("mock1")
    operator(stack, "reject", rig.cid)
    reply = refused_and_still(stack, rig, ticket, SPEED)
    assert reply.code == "ticket" and "taken back" in reply.reason, reply


def test_approve_then_revalidate_then_execute_is_refused(stack, rig):
    ticket = rig.approve("mock1")
    operator(stack, "revalidate", rig.cid)
    reply = refused_and_still(stack, rig, ticket, SPEED)
    assert reply.code == "ticket" and "back to validation" in reply.reason, reply


def test_a_fall_that_closes_a_ramp_step_makes_an_issued_ticket_useless(stack, rig):
    """mock1 transfers at 0.25, which opens 0.5; two tickets at 0.5 are issued; the
    first falls (reported by mock1's bridge on its key), which closes the step: the
    second must not run."""
    first = rig.approve("mock1")

    def reported(ticket, execution: str, state: str) -> None:
        out = Outcome(
            execution,
            "mock1",
            rig.cid,
            rig.motion.content_hash(),
            "mock",
            ticket.speed,
            state,
            1.0,
            "",
            time.time(),
            Summary(),
            ticket=ticket.nonce,
        )
        stack.session.put(ROBOT_OUTCOME.build(robot="mock1", execution=execution), out.encode())
        stack.wait(lambda: rig.state() == state, f"the candidate to be {state}", 20)

    reported(first, "x-first", "transferred")
    second, third = rig.approve("mock1", FASTER), rig.approve("mock1", FASTER)
    reported(second, "x-second", "fell")
    reply = refused_and_still(stack, rig, third, FASTER)
    assert reply.code == "ticket" and "fell on mock1" in reply.reason, reply


def test_the_bridge_plays_the_playback_the_ticket_names(stack, rig):
    """The gate validated 0.6 s of motion time at 0.25 and a 0.2-s settle: the bridge
    plays exactly that (2.4 s of motion), not its own idea of an episode."""
    ticket = rig.approve("mock1")
    assert (ticket.episode_s, ticket.settle_s) == (EPISODE_S, SETTLE_S)
    reply = stack.execute(rig.motion, SPEED, ticket=ticket)
    assert isinstance(reply, Accepted), reply
    assert reply.duration_s == pytest.approx(EPISODE_S / SPEED)
    outcome = stack.final_outcome(reply.execution)
    assert outcome.state == "transferred", outcome.reason
    played = outcome.summary.duration_s  # sampled at 100 Hz from the motion's start
    assert EPISODE_S / SPEED - 0.3 < played <= EPISODE_S / SPEED + 0.05, played


def test_a_ticket_longer_than_the_bridge_plays_is_refused(stack, rig):
    ticket = stack.ticket(rig.motion, SPEED, episode_s=30.0)  # the bridge's cap is 5 s
    reply = refused_and_still(stack, rig, ticket, SPEED)
    assert reply.code == "ticket" and "--max-episode" in reply.reason, reply


def test_a_ticket_cannot_live_a_day():
    with pytest.raises(InputError, match="ticket_ttl_s"):
        RunConfig.from_dict({"gate": {"ticket_ttl_s": 86_400.0}})
