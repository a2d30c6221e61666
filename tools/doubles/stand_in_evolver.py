"""The evolver a robot stack's bridge talks to, stood in for in the test process: it
signs tickets for run :data:`RUN` with the bridge's key, answers the bridge's question
whether one still stands (yes, unless :meth:`StandInEvolver.revoke` took it back) and
acknowledges final outcomes, tagged as the evolver tags them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import zenoh

from models.gate.tickets import PostureTicket, Ticket, load_or_create_key, sign, sign_posture
from models.motion.keyframes import Motion
from models.motion.speed import Playback
from models.vocab import Target
from models.wire.attested import OutcomeAck, TicketCheck, TicketStanding
from models.wire.codec import MessageError
from models.wire.keys import ROBOT_OUTCOME_ACK, RUN_TICKET
from models.wire.posture import PostureRequest
from models.wire.robot_protocol import Outcome

RUN = "stack"


class StandInEvolver:
    def __init__(self, key_file: Path, robot: str, episode_s: float, settle_s: float) -> None:
        """``key_file``: the bridge's ticket key (made if missing); ``episode_s`` and
        ``settle_s``: the playback its tickets name unless told otherwise."""
        self.key_file, self.key = key_file, load_or_create_key(key_file)
        self.robot, self.episode_s, self.settle_s = robot, episode_s, settle_s
        self.revoked: dict[str, str] = {}

    def ticket(self, motion: Motion, speed: float, **override: Any) -> Ticket:
        """A ticket signed with the bridge's key for ``motion`` on this robot, the mock
        (``target``, ``robot``, ``episode_s``, ``settle_s``, ``run``, ``ttl_s`` may be
        given)."""
        playback = Playback(
            override.pop("episode_s", self.episode_s),
            speed,
            override.pop("settle_s", self.settle_s),
        )
        return sign(
            self.key,
            motion.content_hash(),
            "cand-1",
            override.pop("target", Target.MOCK),
            playback,
            robot=override.pop("robot", self.robot),
            run=override.pop("run", RUN),
            **override,
        )

    def revoke(self, ticket: Ticket, why: str) -> None:
        """Take a ticket back, as the evolver does on a rejection or a fall."""
        self.revoked[ticket.nonce] = why

    def serve(self, session: zenoh.Session) -> zenoh.Queryable:
        """Answer the bridge's ticket checks on ``session`` (undeclared with it)."""
        return session.declare_queryable(RUN_TICKET.build(run=RUN), self._on_ticket_check)

    def _on_ticket_check(self, query: zenoh.Query) -> None:
        try:
            payload = query.payload.to_bytes() if query.payload is not None else None
            check = TicketCheck.decode(payload)
            answer = TicketStanding.answer(self.key, check, self.revoked.get(check.nonce))
            query.reply(query.key_expr, answer.encode())
        except MessageError as exc:
            query.reply_err(str(exc).encode())
        finally:
            query.drop()

    def posture_ticket(self, request: PostureRequest, **override: Any) -> PostureTicket:
        """A posture ticket signed with the bridge's key for ``request`` on this robot."""
        fields: dict[str, Any] = {
            "robot": self.robot,
            "target": Target.MOCK,
            "speed": request.speed,
        }
        fields |= {"command": request.command, "posture": request.posture, **override}
        return sign_posture(self.key, **fields)

    def acknowledge(self, session: zenoh.Session, outcome: Outcome) -> None:
        """Tell the bridge the final ``outcome`` is stored, as the evolver does."""
        ack = OutcomeAck.of(self.key, self.robot, outcome.execution)
        session.put(
            ROBOT_OUTCOME_ACK.build(robot=self.robot, execution=outcome.execution), ack.encode()
        )
