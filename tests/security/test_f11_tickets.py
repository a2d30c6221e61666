"""Issue 27, finding 11 (the ticket part): a ticket runs once, on one robot, and the
bridge's record that it ran is on the disk before anything moves.

From outside: an operator asks the real gate (over real Zenoh) for a ticket without
naming a robot, or hands the bridge a robot-less ticket; and the nonce store is watched
for the fsyncs that make a claim survive a power cut.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from gate_rig import RUN_ID, SPEED, GateRig

from models.gate.tickets import Ticket, TicketError, UsedNonces
from models.wire.candidates import GateRequest
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_GATE

KEY = bytes(range(32))


@pytest.fixture
def rig(tmp_path, zsession: zenoh.Session) -> Iterator[tuple[zenoh.Session, GateRig]]:
    with GateRig(tmp_path / "run.db", zsession, KEY) as r:
        yield zsession, r


def test_the_gate_issues_no_ticket_without_a_robot(rig):
    session, gate = rig
    request = GateRequest("approve", gate.cid, "mock", SPEED, operator="ada")
    key = RUN_GATE.build(run=RUN_ID, verb="approve")
    (reply,) = session.get(key, payload=request.encode(), timeout=10)
    assert reply.ok is None, "the gate signed a ticket every robot of the target may run"
    assert "name the robot" in decode_error(reply.err.payload.to_bytes())
    assert gate.state() == "validated"


def test_a_robot_less_ticket_is_not_a_ticket(rig):
    _, gate = rig
    named = gate.approve("mock1").to_dict()
    with pytest.raises(TicketError, match="robot must not be empty"):
        Ticket.from_dict(named | {"robot": ""})


def test_a_claimed_nonce_is_fsynced_with_its_folder_before_the_claim_returns(
    tmp_path, monkeypatch, rig
):
    _, gate = rig
    synced: list[Path] = []
    fsync = os.fsync

    def watched(fd: int) -> None:
        synced.append(Path(os.readlink(f"/proc/self/fd/{fd}")))
        fsync(fd)

    monkeypatch.setattr(os, "fsync", watched)
    path = tmp_path / "state" / "mock1.nonces.json"
    path.parent.mkdir()
    UsedNonces(path).claim(gate.approve("mock1"))
    assert path.parent in synced, "the folder holding the nonce file was not fsynced"
    files = [p for p in synced if p.parent == path.parent and p.name.startswith(path.name)]
    assert files, f"the nonce file was not fsynced (fsynced: {synced})"
