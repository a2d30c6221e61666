"""The evolver's answers a bridge acts on, each tagged with the ticket key
(:mod:`models.gate.macs`), so no other party on the network can give them.

``ticket-check`` — the bridge asks, on ``dualsim/run/<run>/ticket``, right before the
robot moves, whether a ticket still stands, with a fresh random ``challenge``;
``ticket-standing`` is the evolver's answer (``stands``, and ``reason`` when it does not),
tagged over the nonce, the robot, the challenge and the verdict: an old answer cannot be
replayed, nor a "no" turned into a "yes".

``outcome-ack`` — the evolver has stored an execution's final outcome
(``dualsim/robot/<robot>/outcome-ack/<execution>``): only then does the bridge forget it.
"""

from __future__ import annotations

import secrets
from dataclasses import asdict, dataclass

from models.gate.macs import matches, tag
from models.wire.codec import pack, unpack

CHECK_PREFIX = "dualsim.ticket-standing/1"
ACK_PREFIX = "dualsim.outcome-ack/1"


@dataclass(frozen=True)
class TicketCheck:
    nonce: str
    robot: str
    challenge: str

    @classmethod
    def fresh(cls, nonce: str, robot: str) -> TicketCheck:
        return cls(nonce, robot, secrets.token_hex(16))

    def encode(self) -> bytes:
        return pack("ticket-check", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> TicketCheck:
        f = unpack(payload, "ticket-check")
        return cls(f.str("nonce", 64), f.str("robot", 200), f.str("challenge", 64))


@dataclass(frozen=True)
class TicketStanding:
    nonce: str
    robot: str
    challenge: str
    stands: bool
    reason: str
    signature: str

    @classmethod
    def answer(cls, key: bytes, check: TicketCheck, refusal: str | None) -> TicketStanding:
        """The evolver's tagged answer: the ticket stands unless ``refusal`` says why not."""
        stands, reason = refusal is None, refusal or ""
        parts = (check.nonce, check.robot, check.challenge, stands, reason)
        return cls(*parts, tag(key, CHECK_PREFIX, *parts))

    def answers(self, key: bytes, check: TicketCheck) -> bool:
        """Whether this is the evolver's answer to exactly ``check``."""
        mine = (self.nonce, self.robot, self.challenge)
        parts = (*mine, self.stands, self.reason)
        return mine == (check.nonce, check.robot, check.challenge) and matches(
            key, self.signature, CHECK_PREFIX, *parts
        )

    def encode(self) -> bytes:
        return pack("ticket-standing", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> TicketStanding:
        f = unpack(payload, "ticket-standing")
        return cls(
            f.str("nonce", 64),
            f.str("robot", 200),
            f.str("challenge", 64),
            f.bool("stands"),
            f.str("reason", 2000),
            f.str("signature", 64),
        )


@dataclass(frozen=True)
class OutcomeAck:
    robot: str
    execution: str
    signature: str

    @classmethod
    def of(cls, key: bytes, robot: str, execution: str) -> OutcomeAck:
        return cls(robot, execution, tag(key, ACK_PREFIX, robot, execution))

    def proves(self, key: bytes, robot: str, execution: str) -> bool:
        """Whether this is the evolver's acknowledgement of ``execution`` on ``robot``."""
        return (self.robot, self.execution) == (robot, execution) and matches(
            key, self.signature, ACK_PREFIX, robot, execution
        )

    def encode(self) -> bytes:
        return pack("outcome-ack", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> OutcomeAck:
        f = unpack(payload, "outcome-ack")
        return cls(f.str("robot", 200), f.str("execution", 200), f.str("signature", 64))
