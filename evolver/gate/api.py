"""The gate verbs on Zenoh: ``dualsim/run/<run>/gate/{list,approve,reject,revalidate}``,
``dualsim/run/<run>/ticket``, where a bridge asks whether a ticket still stands, and
``.../gate/posture``, which issues posture tickets (:mod:`evolver.gate.posture_grant`)
only here, while the run serves, ``.../gate/suggest``, a robot's next play, and
``.../gate/measure``, the ball travel an operator measured for one
(:mod:`evolver.gate.adaptation`).

Queries are answered from one thread (:class:`runtime.inbox.Inbox`), so decisions
are taken one at a time and a slow one never holds up Zenoh; a ticket check is answered
in the same order, so a rejection that arrived first has taken the ticket back. A
refusal is an ``error`` reply that says why; nothing changes.
"""

from __future__ import annotations

import logging
from functools import partial

import zenoh

from evolver.gate.adaptation import measure, suggestion
from evolver.gate.service import Gate
from models.errors import InputError
from models.wire.attested import TicketCheck
from models.wire.candidates import GATE_VERBS, GateReply, GateRequest
from models.wire.evaluation import encode_error
from models.wire.keys import RUN_GATE, RUN_TICKET
from models.wire.posture import POSTURE_VERB, PostureTicketRequest, encode_posture_ticket
from models.wire.suggestion import MEASURE_VERB, SUGGEST_VERB, Measurement, SuggestRequest
from runtime.inbox import Inbox

log = logging.getLogger("evolver.gate")


class GateAPI:
    def __init__(self, session: zenoh.Session, run_id: str, gate: Gate) -> None:
        self.gate = gate
        self._inbox = Inbox(session, "gate-api")
        for verb in GATE_VERBS:
            key = RUN_GATE.build(run=run_id, verb=verb)
            self._inbox.add(key, partial(self.handle, verb), reply_on=key)
        tickets = RUN_TICKET.build(run=run_id)
        self._inbox.add(tickets, self.check_ticket, reply_on=tickets)
        key = RUN_GATE.build(run=run_id, verb=POSTURE_VERB)
        self._inbox.add(key, self.handle_posture, reply_on=key)
        key = RUN_GATE.build(run=run_id, verb=SUGGEST_VERB)
        self._inbox.add(key, self.handle_suggest, reply_on=key)
        key = RUN_GATE.build(run=run_id, verb=MEASURE_VERB)
        self._inbox.add(key, self.handle_measure, reply_on=key)
        self._inbox.start()

    def check_ticket(self, payload: bytes | None) -> tuple[bool, bytes]:
        """A bridge's :class:`TicketCheck`, answered with the tagged standing."""
        try:
            check = TicketCheck.decode(payload)
        except InputError as exc:
            log.warning("ticket check refused: %s", exc)
            return False, encode_error(str(exc))
        refusal = self.gate.ticket_standing(check.nonce, check.robot)
        if refusal is not None:
            log.warning("ticket %s for %s does not stand: %s", check.nonce, check.robot, refusal)
        return True, self.gate.answer_check(check, refusal).encode()

    def handle(self, verb: str, payload: bytes | None) -> tuple[bool, bytes]:
        try:
            request = GateRequest.decode(payload, verb)
        except InputError as exc:
            log.warning("gate %s refused: %s", verb, exc)
            return False, encode_error(str(exc))
        return self.handle_with(self.gate, request)

    def handle_posture(self, payload: bytes | None) -> tuple[bool, bytes]:
        try:
            request = PostureTicketRequest.decode(payload)
            return True, encode_posture_ticket(self.gate.posture_ticket(request))
        except InputError as exc:
            log.warning("gate posture refused: %s", exc)
            return False, encode_error(str(exc))

    def handle_suggest(self, payload: bytes | None) -> tuple[bool, bytes]:
        try:
            return True, suggestion(self.gate, SuggestRequest.decode(payload)).encode()
        except InputError as exc:
            log.warning("gate suggest refused: %s", exc)
            return False, encode_error(str(exc))

    def handle_measure(self, payload: bytes | None) -> tuple[bool, bytes]:
        try:
            m = measure(self.gate, Measurement.decode(payload))
        except InputError as exc:
            log.warning("gate measure refused: %s", exc)
            return False, encode_error(str(exc))
        log.info("%s measured %.2f m for %s on %s", m.operator, m.ball_m, m.execution, m.robot)
        return True, m.encode()

    @staticmethod
    def handle_with(gate: Gate, r: GateRequest) -> tuple[bool, bytes]:
        """Carry out one decoded request: (ok, gate-reply or error payload)."""
        try:
            if r.verb == "list":
                views = gate.listing()
                if r.candidate:
                    views = [v for v in views if v.id == r.candidate]
                return True, GateReply(candidates=tuple(views)).encode()
            if r.verb == "approve":
                ticket, motion, view = gate.approve(r.approval())
                log.info(
                    "%s approved for %s at %.2f by %s", r.candidate, r.target, r.speed, r.operator
                )
                return True, GateReply(candidate=view, ticket=ticket, motion=motion).encode()
            if r.verb == "reject":
                c = gate.reject(r.candidate, r.reason, r.operator)
            else:
                c = gate.revalidate(r.candidate, r.operator)
            return True, GateReply(candidate=gate.view(c)).encode()
        except InputError as exc:
            log.warning("gate %s refused: %s", r.verb, exc)
            return False, encode_error(str(exc))

    def close(self) -> None:
        self._inbox.close()
