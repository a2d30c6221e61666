"""A robot's ledger loses nothing when the evolver or the bridge is killed with -9, and its
speed ramp follows what the robot did: a real served run, a real bridge on the mock
robot, tickets from the gate verbs, and ``dualsim-gate ledger`` reading the store."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from short_run import RAMP_GATE, SHORT_RUN

from models.gate.tickets import Ticket
from models.motion.keyframes import Motion
from models.wire.candidates import GateReply, GateRequest
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_GATE
from models.wire.robot_protocol import Accepted
from tools.doubles.robot_stack import RobotStack, wait_for

pytestmark = [pytest.mark.world, pytest.mark.slow]
BIN = Path(sys.executable).parent
RUN = SHORT_RUN + RAMP_GATE


class Served:
    """``dualsim-evolver run --serve`` on the robot stack's Zenoh, with the bridge's key."""

    def __init__(self, tmp: Path, stack: RobotStack, listen: str) -> None:
        self.db, self.stack, self.listen = tmp / "ledger.db", stack, listen
        (tmp / "run.toml").write_text(RUN)
        self.config = tmp / "run.toml"
        self.proc: subprocess.Popen | None = None

    def start(self, resume: bool = False) -> None:
        cmd = [str(BIN / "dualsim-evolver"), "run", "--db", str(self.db)]
        cmd += ["--resume"] if resume else ["--run-file", str(self.config)]
        cmd += ["--local-workers", "2", "--run-id", "lrun", "--serve"]
        cmd += ["--ticket-key", str(self.stack.key_file), "-e", self.stack.endpoint]
        cmd += ["-l", self.listen]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def kill(self) -> None:
        assert self.proc is not None
        self.proc.kill()
        self.proc.wait()

    def ask(self, request: GateRequest) -> GateReply:
        key = RUN_GATE.build(run="lrun", verb=request.verb)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            for reply in self.stack.session.get(key, payload=request.encode(), timeout=10):
                if reply.ok is not None:
                    return GateReply.decode(reply.ok.payload.to_bytes())
                raise AssertionError(decode_error(reply.err.payload.to_bytes()))
            time.sleep(0.5)  # no evolver answers yet
        raise AssertionError(f"no evolver answered {request.verb}")

    def stored(self, execution: str) -> str | None:
        """The execution's stored outcome, once the candidate has moved on to it too."""
        with sqlite3.connect(self.db) as con:
            row = con.execute(
                "SELECT e.state FROM executions e JOIN candidates c ON c.id = e.candidate"
                " WHERE e.id = ? AND c.state = e.state",
                (execution,),
            ).fetchone()
        return None if row is None else row[0]


def _validated(served: Served) -> str:
    """A candidate validated at the ramp's first two steps."""

    def found() -> str | None:
        listing = served.ask(GateRequest("list")).candidates or ()
        return next((c.id for c in listing if {0.25, 0.3} <= set(c.validated_speeds())), None)

    return wait_for(found, "a candidate validated at 0.25 and 0.3", 240.0)


def _approve(served: Served, cid: str, speed: float, robot: str = "mock1") -> tuple[Ticket, Motion]:
    reply = served.ask(GateRequest("approve", cid, "mock", speed, operator="ada", robot=robot))
    assert reply.ticket is not None and reply.motion is not None
    assert reply.ticket.robot == robot
    return reply.ticket, reply.motion


def _refused(served: Served, cid: str, speed: float, robot: str) -> str:
    try:
        _approve(served, cid, speed, robot)
    except AssertionError as refusal:
        return str(refusal)
    raise AssertionError(f"{cid} was approved at {speed} for {robot}")


def test_the_ledger_keeps_every_execution_across_kill_9_of_the_evolver_and_the_bridge(
    tmp_path, endpoint2
):
    with RobotStack(tmp_path) as stack:
        stack.heartbeats(True)
        served = Served(tmp_path, stack, endpoint2)
        served.start()
        try:
            cid, speed = _validated(served), 0.25
            ran: list[tuple[str, str]] = []  # (execution, how it ended on the robot)

            def run(ticket: Ticket, motion: Motion, during=None) -> str:
                stack.reset_robot()
                reply = stack.execute(motion, speed, ticket=ticket)
                assert isinstance(reply, Accepted), reply
                if during is not None:
                    stack.wait_running(reply.execution, 0.2)
                    during()
                return reply.execution

            # 1. A plain execution.
            first = run(*_approve(served, cid, speed))
            ran.append((first, stack.final_outcome(first).state))
            wait_for(lambda: served.stored(first) == ran[0][1], "the first outcome stored", 30)
            # The ramp: 0.3 opens on mock1 only if the robot's run at 0.25 transferred.
            assert "not yet open on mock2's ramp" in _refused(served, cid, 0.3, "mock2")
            if ran[0][1] == "transferred":
                _approve(served, cid, 0.3)
            else:
                assert "fell at 0.25" in _refused(served, cid, 0.3, "mock1")
            # 2. The evolver killed -9 while the robot plays; the run comes back with --resume.
            second = run(*_approve(served, cid, speed), during=served.kill)
            ran.append((second, stack.final_outcome(second).state))
            served.start(resume=True)
            wait_for(lambda: served.stored(second) == ran[1][1], "the missed outcome", 60)
            # 3. The bridge killed -9 mid-motion: restarted, it reports the execution aborted.
            third = run(*_approve(served, cid, speed), during=stack.kill_bridge)
            stack.start_bridge()
            stack.heartbeats(True)
            wait_for(lambda: served.stored(third) == "aborted", "the killed execution", 60)
            ran.append((third, "aborted"))
        finally:
            if served.proc is not None and served.proc.poll() is None:
                served.proc.terminate()
                served.proc.wait(60)
    out = subprocess.run(
        [str(BIN / "dualsim-gate"), "ledger", "--db", str(served.db), "--robot", "mock1", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    book = json.loads(out.stdout)
    entries = book["executions"]
    assert [(e["execution"], e["outcome"]) for e in entries] == ran
    assert {e["operator"] for e in entries} == {"ada"} and {e["speed"] for e in entries} == {speed}
    for e in entries[:2]:  # the ones the bridge saw to their end carry what they cost
        assert e["hottest_joint"] and e["peak_temperature"] >= 25 and e["peak_current"] > 0
    assert sum(book["joint_load"].values()) > 0
    falls = sum(1 for _, state in ran if state == "fell")
    assert sum(book["falls_per_day"].values()) == falls
    text = subprocess.run(
        [str(BIN / "dualsim-gate"), "ledger", "--db", str(served.db), "--robot", "mock1"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout
    print(text)
    assert "mock1: 3 executions" in text and "cumulative joint load" in text
    only = subprocess.run(
        [str(BIN / "dualsim-gate"), "ledger", "--db", str(served.db)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout
    assert only == text  # the store's one robot needs no --robot
