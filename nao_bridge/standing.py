"""Whether a ticket still stands, asked of the evolver that issued it right before the
robot moves.

Why ask, and not only trust a short expiry: a ticket is taken back when its candidate is
rejected, sent back to validation, or falls, and it must be useless from that moment,
not once it expires. A list of revocations pushed to the bridge could be one the bridge
missed (a put sent while a router is down is lost silently); a question has an answer or
has none. So the bridge asks on ``dualsim/run/<run>/ticket`` (the run the ticket names)
with a fresh challenge, and honours only an answer tagged with the ticket key over that
challenge (:class:`models.wire.attested.TicketStanding`): nobody else can say "stands",
and no old answer passes. No such answer within :data:`ASK_TIMEOUT_S` is a refusal: the
bridge fails closed, and a ticket outlives no evolver.
"""

from __future__ import annotations

import logging

import zenoh

from models.gate.tickets import Ticket
from models.wire.attested import TicketCheck, TicketStanding
from models.wire.codec import MessageError
from models.wire.keys import RUN_TICKET
from nao_bridge.safety import Refusal

log = logging.getLogger("bridge")
#: How long the bridge waits for the evolver's answer (s).
ASK_TIMEOUT_S = 3.0


def confirm(session: zenoh.Session, key: bytes, ticket: Ticket) -> None:
    """Return if the ticket's evolver says it stands; else raise Refusal("ticket")."""
    check = TicketCheck.fresh(ticket.nonce, ticket.robot)
    where = RUN_TICKET.build(run=ticket.run)
    said = ""
    try:
        replies = session.get(where, payload=check.encode(), timeout=ASK_TIMEOUT_S)
        for reply in replies:
            if reply.ok is None:
                if reply.err is not None:
                    said = reply.err.payload.to_bytes().decode(errors="replace")[:200]
                continue
            try:
                standing = TicketStanding.decode(reply.ok.payload.to_bytes())
            except MessageError as exc:
                said = str(exc)
                continue
            if not standing.answers(key, check):
                said = "an answer not tagged with the ticket key was ignored"
                continue
            if standing.stands:
                return
            raise Refusal("ticket", f"the evolver of run {ticket.run} says: {standing.reason}")
    except zenoh.ZError as exc:
        said = str(exc)
    raise Refusal(
        "ticket",
        f"the evolver of run {ticket.run} did not confirm the ticket within "
        f"{ASK_TIMEOUT_S:g} s" + (f" ({said})" if said else "") + ": nothing moved",
    )
