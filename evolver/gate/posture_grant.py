"""Posture tickets: the evolver's permission for one posture command on one robot.

Posture commands move the robot (a stand-up from the floor is a large motion), so the
bridge takes them only with a ticket, as it takes executions; the evolver issues them
while its run serves, to whoever may query the gate (in the ``secure`` profile, the
operator console), each short-lived and written to the run's audit log.
"""

from __future__ import annotations

import logging

from evolver.store import RunStore
from models.gate.tickets import PostureTicket, sign_posture
from models.wire.posture import PostureTicketRequest

log = logging.getLogger("evolver.gate")


def grant_posture(key: bytes, store: RunStore, r: PostureTicketRequest) -> PostureTicket:
    ticket = sign_posture(key, r.robot, r.target, r.command, r.posture, r.speed)
    operator = r.operator or "operator"
    what = f"{r.command} {r.posture}".strip()
    store.audit(
        operator,
        "posture.ticket",
        {"robot": r.robot, "target": r.target, "command": r.command, "posture": r.posture,
         "speed": r.speed, "nonce": ticket.nonce, "expires": ticket.expires},
    )  # fmt: skip
    log.info("posture ticket for %s on %s at %g, for %s", what, r.robot, r.speed, operator)
    return ticket
