"""The gate's messages: the verbs an operator sends, and the candidate view the evolver
publishes and replies with — the message the console is built around.

``gate`` (query payload on ``dualsim/run/<run>/gate/<verb>``): :class:`GateRequest`.
``gate-reply``: :class:`GateReply`, the listing (``candidates``) or one ``candidate``,
with the ``ticket`` and ``motion`` after an approval. ``candidate`` (published on
``dualsim/run/<run>/candidates/<id>`` at every change): ``{"candidate": CandidateView}``.

A :class:`CandidateView` is::

    {"id", "state", "verdict" (None before a verdict), "reason", "generation", "fitness",
     "genome", "motion_hash",
     "speeds": [{"speed", "verdict", "reason", "reference_fitness", "predicted_ball_dx"}],
     "trials": [{"stage", "trial", "speed", "engine", "scenario": Scenario,
                 "episode": Episode}],
     "executions": [{"id", "robot", "target", "speed", "state", "started",
                     "summary": Summary + {"reason", "progress"}}],
     "history": [{"time", "from" ("" for the first), "to", "cause", "actor"}]}

Decoding checks every field and names the one that is wrong. The view's parts (trials,
executions, transitions) are in :mod:`models.wire.candidate_records`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, TypeVar

from models.checks import number, text
from models.errors import InputError
from models.gate.ramp import RampPosition
from models.gate.ramp import position as ramp_position
from models.gate.speeds import SpeedVerdict, at_speed
from models.gate.tickets import Ticket
from models.motion.keyframes import Motion
from models.vocab import (
    CANDIDATE_STATES,
    TARGETS,
    VERDICTS,
    CandidateState,
    Verdict,
)
from models.wire.candidate_records import ExecutionRecord, Transition, Trial, built, choice, nested
from models.wire.codec import Fields, MessageError, brief, pack, unpack

GATE_VERBS = ("list", "approve", "reject", "revalidate")
#: The most candidates, trials, executions or transitions one view or listing carries.
MAX_ITEMS = 100_000

T = TypeVar("T")


@dataclass(frozen=True)
class ApproveRequest:
    candidate: str
    target: str
    speed: float
    operator: str = "operator"
    #: The robot the ticket is for: it runs there, once, as that robot's speed ramp allows.
    robot: str = ""

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise InputError(
                f"approve: target must be one of {', '.join(TARGETS)}, got {brief(self.target)}"
            )
        number("approve speed", self.speed, 1e-3, 1.0)
        if not text("approve robot", self.robot, 200):
            raise InputError(
                "approve: name the robot the ticket is for (a ticket runs once, on one robot)"
            )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class GateRequest:
    """A gate verb's query payload: ``{"v": 1, "kind": "gate", "verb": ..., ...}``;
    ``candidate`` for all but list, ``target``/``speed`` (and ``robot``, whose speed ramp
    decides) for approve, ``reason`` for reject."""

    verb: str
    candidate: str = ""
    target: str = ""
    speed: float = 0.0
    reason: str = ""
    operator: str = "operator"
    robot: str = ""

    def encode(self) -> bytes:
        return pack("gate", asdict(self))

    def approval(self) -> ApproveRequest:
        """This request as an approval (checked: target and speed)."""
        return ApproveRequest(self.candidate, self.target, self.speed, self.operator, self.robot)

    @classmethod
    def decode(cls, payload: bytes | None, verb: str) -> GateRequest:
        if verb not in GATE_VERBS:
            raise MessageError(f"gate: unknown verb {verb!r}")
        if verb == "list" and not payload:
            return cls("list")
        f = unpack(payload, "gate")
        if f.str("verb", 20) != verb:
            raise MessageError(f"gate: payload is for {f.data['verb']!r}, sent to {verb!r}")
        get = lambda name, kind: getattr(f, kind)(name) if f.optional(name) else None  # noqa: E731
        request = cls(
            verb=verb,
            candidate=get("candidate", "str") or "",
            target=get("target", "str") or "",
            speed=get("speed", "float") or 0.0,
            reason=get("reason", "str") or "",
            operator=get("operator", "str") or "operator",
            robot=get("robot", "str") or "",
        )
        if verb != "list" and not request.candidate:
            raise MessageError(f"gate {verb}: missing field 'candidate'")
        if verb == "approve":
            request.approval()
        return request


def validated_speeds(speeds: Sequence[SpeedVerdict]) -> tuple[float, ...]:
    """The validated ones of a candidate's speeds, slowest first."""
    return tuple(sorted(s.speed for s in speeds if s.verdict == Verdict.VALIDATED))


def robot_ramp(
    steps: Sequence[float],
    speeds: Sequence[SpeedVerdict],
    executions: Sequence[ExecutionRecord],
    robot: str,
) -> RampPosition | None:
    """Where a candidate stands on ``robot``'s speed ramp, from its verdicts per speed and
    its executions there, oldest first: the one reading the evolver's refusals and the
    console's offer share."""
    done = [
        (x.speed, str(x.state))
        for x in sorted(executions, key=lambda x: x.started)
        if robot and x.robot == robot
    ]
    return ramp_position(steps, validated_speeds(speeds), done)


def _items(f: Fields, name: str, build: Callable[[Fields], T]) -> tuple[T, ...]:
    return tuple(build(item) for item in f.maps(name, MAX_ITEMS))


@dataclass(frozen=True)
class CandidateView:
    """Everything known of one candidate: what the console shows and ``dualsim-gate list
    --json`` prints."""

    id: str
    state: CandidateState
    verdict: Verdict | None
    reason: str
    generation: int
    fitness: float
    genome: str
    motion_hash: str
    speeds: tuple[SpeedVerdict, ...] = ()
    trials: tuple[Trial, ...] = ()
    executions: tuple[ExecutionRecord, ...] = ()
    history: tuple[Transition, ...] = ()

    @property
    def falls(self) -> int:
        return sum(t.episode.fell for t in self.trials)

    def validated_speeds(self) -> tuple[float, ...]:
        """The speeds a ticket may be asked for, slowest first."""
        return validated_speeds(self.speeds)

    def ramp_position(self, steps: Sequence[float], robot: str) -> RampPosition | None:
        """Where this candidate stands on ``robot``'s speed ramp (see :func:`robot_ramp`)."""
        return robot_ramp(steps, self.speeds, self.executions, robot)

    def at_speed(self, speed: float) -> SpeedVerdict | None:
        return at_speed(self.speeds, speed)

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "state": self.state,
            "verdict": self.verdict,
            "reason": self.reason,
            "generation": self.generation,
            "fitness": self.fitness,
            "genome": self.genome,
            "motion_hash": self.motion_hash,
            "speeds": [v.to_dict() for v in self.speeds],
            "trials": [t.to_dict() for t in self.trials],
            "executions": [x.to_dict() for x in self.executions],
            "history": [h.to_dict() for h in self.history],
        }

    def encode(self) -> bytes:
        """The ``candidate`` message published at each change."""
        return pack("candidate", {"candidate": self.to_dict()})

    @classmethod
    def decode(cls, payload: bytes | None) -> CandidateView:
        return cls.from_fields(unpack(payload, "candidate").map("candidate"))

    @classmethod
    def from_fields(cls, f: Fields) -> CandidateView:
        verdict = f.data.get("verdict")
        reason = f.data.get("reason")
        return cls(
            id=f.str("id", 200),
            state=choice(f, "state", CANDIDATE_STATES, CandidateState),
            verdict=None if verdict is None else choice(f, "verdict", VERDICTS, Verdict),
            reason="" if reason is None else f.str("reason"),
            generation=f.int("generation", 0),
            fitness=f.float("fitness"),
            genome=f.str("genome", 200),
            motion_hash=f.str("motion_hash", 64),
            speeds=tuple(
                built(v.where, v.data, SpeedVerdict.from_dict)
                for v in (f.maps("speeds", MAX_ITEMS) if f.optional("speeds") else [])
            ),
            trials=_items(f, "trials", Trial.from_fields),
            executions=_items(f, "executions", ExecutionRecord.from_fields),
            history=_items(f, "history", Transition.from_fields),
        )


@dataclass(frozen=True)
class GateReply:
    """A gate verb's answer: the listing for ``list``; the candidate as it now is for the
    others, with the signed ticket and the motion it is for after ``approve``."""

    candidates: tuple[CandidateView, ...] | None = None
    candidate: CandidateView | None = None
    ticket: Ticket | None = None
    motion: Motion | None = None

    def encode(self) -> bytes:
        body: dict[str, Any] = {}
        if self.candidates is not None:
            body["candidates"] = [c.to_dict() for c in self.candidates]
        if self.candidate is not None:
            body["candidate"] = self.candidate.to_dict()
        if self.ticket is not None:
            body["ticket"] = self.ticket.to_dict()
        if self.motion is not None:
            body["motion"] = self.motion.to_dict()
        return pack("gate-reply", body)

    def to_dict(self) -> dict[str, Any]:
        """The reply as plain data (what ``dualsim-gate --json`` prints)."""
        return unpack(self.encode(), "gate-reply").data

    @classmethod
    def decode(cls, payload: bytes | None) -> GateReply:
        f = unpack(payload, "gate-reply")
        return cls(
            candidates=_items(f, "candidates", CandidateView.from_fields)
            if f.optional("candidates")
            else None,
            candidate=CandidateView.from_fields(f.map("candidate"))
            if f.optional("candidate")
            else None,
            ticket=nested(f, "ticket", Ticket.from_dict) if f.optional("ticket") else None,
            motion=nested(f, "motion", Motion.from_dict) if f.optional("motion") else None,
        )
