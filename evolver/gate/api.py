"""The gate verbs on Zenoh: ``dualsim/run/<run>/gate/{list,approve,reject,revalidate}``.

Queries are handed from Zenoh's callback to one thread, so decisions are
taken one at a time and a slow one never holds up Zenoh. A refusal is an
``error`` reply that says why; nothing changes.
"""

from __future__ import annotations

import logging
import queue
import threading

import zenoh

from evolver.gate.service import Gate
from models.errors import InputError
from models.wire.candidates import GATE_VERBS, ApproveRequest, GateReply, GateRequest
from models.wire.evaluation import encode_error
from models.wire.keys import RUN_GATE

log = logging.getLogger("evolver.gate")


class GateAPI:
    def __init__(self, session: zenoh.Session, run_id: str, gate: Gate) -> None:
        self.gate = gate
        self._inbox: queue.Queue[tuple[str, zenoh.Query]] = queue.Queue()
        self._stop = threading.Event()
        self._queryables = [
            session.declare_queryable(
                RUN_GATE.build(run=run_id, verb=verb), lambda q, v=verb: self._inbox.put((v, q))
            )
            for verb in GATE_VERBS
        ]
        self._keys = {verb: RUN_GATE.build(run=run_id, verb=verb) for verb in GATE_VERBS}
        self._thread = threading.Thread(target=self._serve, name="gate-api", daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                verb, query = self._inbox.get(timeout=0.2)
            except queue.Empty:
                continue
            try:
                payload = query.payload.to_bytes() if query.payload is not None else None
                ok, reply = self.handle(verb, payload)
                if ok:
                    query.reply(self._keys[verb], reply)
                else:
                    query.reply_err(reply)
            except zenoh.ZError as exc:
                log.warning("gate %s reply failed: %s", verb, exc)
            finally:
                query.drop()

    def handle(self, verb: str, payload: bytes | None) -> tuple[bool, bytes]:
        try:
            request = GateRequest.decode(payload, verb)
        except InputError as exc:
            log.warning("gate %s refused: %s", verb, exc)
            return False, encode_error(str(exc))
        return self.handle_with(self.gate, request)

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
                ticket, motion, view = gate.approve(
                    ApproveRequest(r.candidate, r.target, r.speed, r.operator)
                )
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
        self._stop.set()
        self._thread.join(5)
        for q in self._queryables:
            q.undeclare()
