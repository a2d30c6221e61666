"""The robot-side messages: what the bridge and its clients say on ``dualsim/robot/<name>/*``.

MessagePack maps with ``"v": 1`` and a ``"kind"`` (:mod:`models.wire.codec`). Joint lists
are the 24 modelled joints in genome order (:data:`models.robot.joints.JOINT_NAMES`), in rad.

``state`` — the bridge publishes it on ``.../state`` (100 Hz by default)::

    {"robot": str, "target": "mock"|"nao", "time": unix s, "seq": int,
     "connected": bool,            # the NAOqi link is up; if not, the lists are empty
     "joints": [24], "stiffness": [24 in 0..1], "imu": [AngleX, AngleY],
     "tilt": deg,                  # torso from vertical, from the IMU angles
     "fallen": bool, "busy": bool, "execution": str ("" when idle), "progress": 0..1,
     "heartbeat_age": s since the operator's last heartbeat (-1: none yet),
     "max_speed": the bridge's highest speed factor,
     "hottest_joint": str, "max_temperature": deg C (its temperature; 0 unread),
     "falls_last_hour": int,       # falls the bridge saw in the last hour
     "health": str,                # why the bridge would refuse work for heat or falls ("" none)
     "estop": str}                 # why the latched e-stop was pressed ("": not latched)

``execute`` — the query payload on ``.../execute``::

    {"motion": Motion.to_dict(), "ticket": Ticket.to_dict(), "target": "mock"|"nao",
     "speed": (0, 1]}

answered with ``accepted`` ``{"execution", "robot", "candidate", "speed", "duration_s"}``
(planned wall time) or, as an error reply, ``refused`` ``{"code", "reason"}``, where
``code`` is one of :data:`REFUSAL_CODES` and ``reason`` says exactly why.

``outcome`` — the bridge publishes it on ``.../outcome/<execution>`` a few times a second
while the motion runs (``state`` "running") and once at its end, and answers queries
on that key with the latest one::

    {"execution", "robot", "candidate", "motion_hash", "target", "speed",
     "state": "running"|"transferred"|"fell"|"aborted", "progress": 0..1,
     "reason": str,                # why it fell or was aborted ("" otherwise)
     "time": unix s, "summary": Summary,
     "ticket": str}                # the nonce of the ticket it ran on

``transferred``: the motion played to its end and the robot stayed up through the
settling time after it; ``fell``: the robot fell (NAOqi's fall report or the torso past
the fall tilt); ``aborted``: e-stop, lost heartbeat, lost NAOqi link, a NAOqi error or
the bridge shutting down. :class:`~models.wire.tracking.Summary`
(:mod:`models.wire.tracking`) compares what was commanded (the slowed timeline) with what
the joint sensors measured; the final outcome carries the trajectory itself, decimated to
about 10 Hz.

``estop`` — on ``.../estop``, a put (express, top priority) or a query::

    {"operator": str, "reason": str}

Any payload stops the robot, a malformed one too (it is logged). A query is answered
with ``estop_ack`` ``{"robot", "stopped": bool (an execution was aborted), "execution"}``.
The e-stop latches (ISO 13850): every execution and posture command is refused
(``estop``) until a console resets it on ``.../reset`` (:mod:`models.wire.reset`).

``heartbeat`` — the operator console publishes it on ``.../heartbeat`` (5-10 Hz)::

    {"operator": str, "seq": int}
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from models.errors import InputError
from models.gate.tickets import Ticket
from models.motion.keyframes import Motion
from models.vocab import EXECUTION_STATES, FINAL_EXECUTION_STATES, TARGETS
from models.wire.codec import Fields, MessageError, pack, unpack
from models.wire.tracking import Summary, joint_angles, numbers

REFUSAL_CODES = (
    "malformed",  # the request does not decode; the reason names the field
    "target",  # the request is for another kind of robot than this bridge drives
    "speed",  # above the bridge's maximum
    "ticket",  # bad signature, expired, used, or for another motion, target or speed
    "velocity",  # a joint would move faster than allowed at this speed
    "busy",  # another execution is running
    "disconnected",  # no NAOqi link
    "robot",  # the robot is not ready: fallen, or its stiffness is off
    "heartbeat",  # no operator heartbeat: nobody holds the dead-man
    "health",  # a joint is too hot, or the robot fell too often in the last hour
    "estop",  # an e-stop is latched: a console must reset it first
    "internal",  # the bridge failed; nothing moved
)
#: Longer refusal reasons are cut (a reason may quote the offending input).
MAX_REASON = 2000


def _choice(f: Fields, name: str, options: tuple[str, ...]) -> str:
    value = f.str(name, 50)
    if value not in options:
        raise MessageError(f"{f.where}: field {name!r} = {value!r} is not one of {options}")
    return value


@dataclass(frozen=True)
class RobotState:
    robot: str
    target: str
    time: float
    seq: int
    connected: bool
    joints: list[float]
    stiffness: list[float]
    imu: list[float]
    tilt: float
    fallen: bool
    busy: bool
    execution: str
    progress: float
    heartbeat_age: float
    #: The bridge's highest speed factor: the console offers no more.
    max_speed: float
    hottest_joint: str = ""
    max_temperature: float = 0.0
    falls_last_hour: int = 0
    #: Why the bridge would refuse an execution for the robot's health ("" if it would not).
    health: str = ""
    #: Why the latched e-stop was pressed ("": not latched).
    estop: str = ""

    def encode(self) -> bytes:
        return pack("state", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> RobotState:
        f = unpack(payload, "state")
        imu = numbers(f, "imu", 2)
        if len(imu) not in (0, 2):
            raise MessageError("state: field 'imu' must be [AngleX, AngleY] or empty")
        return cls(
            robot=f.str("robot", 200),
            target=_choice(f, "target", TARGETS),
            time=f.float("time", 0.0),
            seq=f.int("seq", 0),
            connected=f.bool("connected"),
            joints=joint_angles(f, "joints", allow_empty=True),
            stiffness=joint_angles(f, "stiffness", allow_empty=True),
            imu=imu,
            tilt=f.float("tilt", 0.0, 180.0),
            fallen=f.bool("fallen"),
            busy=f.bool("busy"),
            execution=f.str("execution", 200),
            progress=f.float("progress", 0.0, 1.0),
            heartbeat_age=f.float("heartbeat_age", -1.0),
            max_speed=f.float("max_speed", 0.0, 1.0),
            hottest_joint=f.str("hottest_joint", 50) if f.optional("hottest_joint") else "",
            max_temperature=f.float("max_temperature", -100.0, 500.0)
            if f.optional("max_temperature")
            else 0.0,
            falls_last_hour=f.int("falls_last_hour", 0) if f.optional("falls_last_hour") else 0,
            health=f.str("health", MAX_REASON) if f.optional("health") else "",
            estop=f.str("estop", MAX_REASON) if f.optional("estop") else "",
        )


@dataclass(frozen=True, eq=False)
class ExecuteRequest:
    motion: Motion
    ticket: Ticket
    target: str
    speed: float

    def encode(self) -> bytes:
        return pack(
            "execute",
            {
                "motion": self.motion.to_dict(),
                "ticket": self.ticket.to_dict(),
                "target": self.target,
                "speed": self.speed,
            },
        )

    @classmethod
    def decode(cls, payload: bytes | None) -> ExecuteRequest:
        f = unpack(payload, "execute")
        target = _choice(f, "target", TARGETS)
        speed = f.float("speed", 0.0, 1.0)
        if speed <= 0.0:
            raise MessageError("execute: field 'speed' must be above 0")
        motion_data, ticket_data = f.map("motion").data, f.map("ticket").data
        for name, data in (("motion", motion_data), ("ticket", ticket_data)):
            if not all(isinstance(k, str) for k in data):
                raise MessageError(f"execute: field {name!r} must have only text keys")
        try:
            motion = Motion.from_dict(motion_data)
        except InputError as exc:
            raise MessageError(f"execute.motion: {exc}") from None
        except Exception as exc:  # whatever a foreign map makes the parser trip on
            raise MessageError(f"execute.motion: unreadable ({type(exc).__name__})") from None
        try:
            ticket = Ticket.from_dict(ticket_data)
        except InputError as exc:
            raise MessageError(f"execute.{exc}") from None
        except Exception as exc:
            raise MessageError(f"execute.ticket: unreadable ({type(exc).__name__})") from None
        return cls(motion, ticket, target, speed)


@dataclass(frozen=True)
class Accepted:
    execution: str
    robot: str
    candidate: str
    speed: float
    duration_s: float

    def encode(self) -> bytes:
        return pack("accepted", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> Accepted:
        f = unpack(payload, "accepted")
        return cls(
            execution=f.str("execution", 200),
            robot=f.str("robot", 200),
            candidate=f.str("candidate", 200),
            speed=f.float("speed", 0.0, 1.0),
            duration_s=f.float("duration_s", 0.0),
        )


@dataclass(frozen=True)
class Refused:
    code: str
    reason: str

    def __post_init__(self) -> None:
        if self.code not in REFUSAL_CODES:
            raise InputError(f"refusal code {self.code!r} is not one of {REFUSAL_CODES}")
        if len(self.reason) > MAX_REASON:
            object.__setattr__(self, "reason", self.reason[: MAX_REASON - 3] + "...")

    def encode(self) -> bytes:
        return pack("refused", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> Refused:
        f = unpack(payload, "refused")
        return cls(code=_choice(f, "code", REFUSAL_CODES), reason=f.str("reason", MAX_REASON))


@dataclass(frozen=True)
class Outcome:
    execution: str
    robot: str
    candidate: str
    motion_hash: str
    target: str
    speed: float
    state: str
    progress: float
    reason: str
    time: float
    summary: Summary
    ticket: str = ""

    @property
    def final(self) -> bool:
        return self.state in FINAL_EXECUTION_STATES

    def encode(self) -> bytes:
        body = asdict(self)
        body["summary"] = self.summary.to_dict()
        return pack("outcome", body)

    @classmethod
    def decode(cls, payload: bytes | None) -> Outcome:
        f = unpack(payload, "outcome")
        return cls(
            execution=f.str("execution", 200),
            robot=f.str("robot", 200),
            candidate=f.str("candidate", 200),
            motion_hash=f.str("motion_hash", 64),
            target=_choice(f, "target", TARGETS),
            speed=f.float("speed", 0.0, 1.0),
            state=_choice(f, "state", EXECUTION_STATES),
            progress=f.float("progress", 0.0, 1.0),
            reason=f.str("reason"),
            time=f.float("time", 0.0),
            summary=Summary.from_fields(f.map("summary")),
            ticket=f.str("ticket", 64) if f.optional("ticket") else "",
        )


@dataclass(frozen=True)
class Estop:
    operator: str = ""
    reason: str = ""

    def encode(self) -> bytes:
        return pack("estop", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> Estop:
        f = unpack(payload, "estop")
        return cls(operator=f.str("operator", 200), reason=f.str("reason", 1000))


@dataclass(frozen=True)
class EstopAck:
    robot: str
    stopped: bool
    execution: str

    def encode(self) -> bytes:
        return pack("estop_ack", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> EstopAck:
        f = unpack(payload, "estop_ack")
        return cls(f.str("robot", 200), f.bool("stopped"), f.str("execution", 200))


@dataclass(frozen=True)
class Heartbeat:
    operator: str
    seq: int

    def encode(self) -> bytes:
        return pack("heartbeat", asdict(self))

    @classmethod
    def decode(cls, payload: bytes | None) -> Heartbeat:
        f = unpack(payload, "heartbeat")
        return cls(operator=f.str("operator", 200), seq=f.int("seq", 0))
