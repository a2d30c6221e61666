"""Operator posture commands on ``dualsim/robot/<name>/posture`` (a query).

A posture command moves the robot, so it needs a ticket as an execution does: the console
asks the evolver for one on ``dualsim/run/<run>/gate/posture`` with a
``posture_ticket_request`` ``{"robot", "target", "command", "posture", "speed",
"operator"}``, answered with ``posture_ticket`` ``{"ticket": PostureTicket}`` (or an
``error``). The request to the bridge::

    {"v": 1, "kind": "posture_request",
     "command": "posture" | "wake" | "rest",
     "posture": one of NAOqi's posture names (for "posture"),
     "speed": (0, 1] fraction of the joints' maximum speed, "operator": str,
     "ticket": PostureTicket.to_dict()}

answered, once the robot has done it, with ``posture_done`` ``{"robot", "command",
"posture", "reached": bool (ALRobotPosture's answer; true for wake and rest), "now":
ALRobotPosture.getPosture() after it}``, or, as an error reply, a ``refused`` of
:mod:`models.wire.robot_protocol` (``busy`` during an execution or another posture
command, ``estop`` while an e-stop is latched, ``ticket`` without a valid, unused ticket
for this robot, command, posture and speed, ``heartbeat`` without an operator holding the
dead-man, ``disconnected``, ``speed`` above the bridge's posture maximum, ``malformed``,
``internal``). ``wake`` stiffens the robot where it is (nothing moves), ``rest`` goes to
Crouch at the request's speed and then relaxes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from models.errors import InputError
from models.gate.tickets import PostureTicket
from models.vocab import TARGETS
from models.wire.codec import Fields, MessageError, pack, unpack

COMMANDS = ("posture", "wake", "rest")
#: The gate verb (``dualsim/run/<run>/gate/posture``) the evolver issues posture tickets on.
POSTURE_VERB = "posture"
#: NAOqi's predefined postures (ALRobotPosture.getPostureList on a NAO).
NAOQI_POSTURES = (
    "Stand", "StandInit", "StandZero", "Crouch", "Sit", "SitRelax", "LyingBelly", "LyingBack",
)  # fmt: skip


@dataclass(frozen=True)
class PostureRequest:
    command: str
    posture: str = ""
    speed: float = 0.3
    operator: str = ""
    ticket: PostureTicket | None = None

    def __post_init__(self) -> None:
        if self.command not in COMMANDS:
            raise InputError(f"posture.command: {self.command!r} is not one of {COMMANDS}")
        if self.command == "posture" and self.posture not in NAOQI_POSTURES:
            raise InputError(
                f"posture.posture: {self.posture!r} is not one of {', '.join(NAOQI_POSTURES)}"
            )
        if not 0.0 < self.speed <= 1.0:
            raise InputError(f"posture.speed: {self.speed} is outside (0, 1]")

    def describe(self) -> str:
        if self.command == "posture":
            return f"{self.posture} at speed {self.speed:g}"
        return self.command

    def encode(self) -> bytes:
        body = asdict(self)
        body["ticket"] = None if self.ticket is None else self.ticket.to_dict()
        return pack("posture_request", body)

    @classmethod
    def decode(cls, payload: bytes | None) -> PostureRequest:
        f = unpack(payload, "posture_request")
        try:
            ticket = f.data.get("ticket")
            return cls(
                command=f.str("command", 20),
                posture=f.str("posture", 40) if f.optional("posture") else "",
                speed=f.float("speed", 1e-3, 1.0) if f.optional("speed") else 0.3,
                operator=f.str("operator", 200) if f.optional("operator") else "",
                ticket=None if ticket is None else PostureTicket.from_dict(f.map("ticket").data),
            )
        except MessageError:
            raise
        except InputError as exc:
            raise MessageError(str(exc)) from None


@dataclass(frozen=True)
class PostureDone:
    robot: str
    command: str
    posture: str
    reached: bool
    now: str

    def encode(self) -> bytes:
        return pack("posture_done", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> PostureDone:
        f: Fields = unpack(payload, "posture_done")
        return cls(
            f.str("robot", 200),
            f.str("command", 20),
            f.str("posture", 40),
            f.bool("reached"),
            f.str("now", 40),
        )


@dataclass(frozen=True)
class PostureTicketRequest:
    """What the console asks the evolver for: a ticket for one posture command."""

    robot: str
    target: str
    command: str
    posture: str = ""
    speed: float = 0.3
    operator: str = ""

    def __post_init__(self) -> None:
        PostureRequest(self.command, self.posture, self.speed)  # the same checks
        if self.target not in TARGETS:
            raise InputError(f"posture ticket: target {self.target!r} is not one of {TARGETS}")
        if not self.robot:
            raise InputError("posture ticket: the robot must be named")

    def encode(self) -> bytes:
        return pack("posture_ticket_request", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> PostureTicketRequest:
        f = unpack(payload, "posture_ticket_request")
        try:
            return cls(
                robot=f.str("robot", 200),
                target=f.str("target", 10),
                command=f.str("command", 20),
                posture=f.str("posture", 40) if f.optional("posture") else "",
                speed=f.float("speed", 1e-3, 1.0) if f.optional("speed") else 0.3,
                operator=f.str("operator", 200) if f.optional("operator") else "",
            )
        except MessageError:
            raise
        except InputError as exc:
            raise MessageError(str(exc)) from None


def encode_posture_ticket(ticket: PostureTicket) -> bytes:
    return pack("posture_ticket", {"ticket": ticket.to_dict()})


def decode_posture_ticket(payload: bytes | None) -> PostureTicket:
    f = unpack(payload, "posture_ticket")
    try:
        return PostureTicket.from_dict(f.map("ticket").data)
    except InputError as exc:
        raise MessageError(str(exc)) from None
