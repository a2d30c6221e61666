"""The parts of a candidate's view (:class:`models.wire.candidates.CandidateView`), each
with its checked decoding: the validation trials, the executions on robots as the
evolver stored their outcomes, and the steps of its life cycle. The evolver's tables
read their rows into these (:mod:`evolver.gate.tables`), so they stand apart from the
gate's requests and replies.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from models.errors import InputError
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.vocab import (
    CANDIDATE_STATES,
    ENGINES,
    EXECUTION_STATES,
    TARGETS,
    CandidateState,
    Engine,
    ExecutionState,
    Target,
)
from models.wire.codec import Fields, MessageError, brief
from models.wire.tracking import Summary

T = TypeVar("T")


def choice(f: Fields, name: str, options: tuple[str, ...], kind: Callable[[str], T]) -> T:
    """Field ``name``, one of ``options``, as ``kind`` (an enum of the vocabulary)."""
    value = f.str(name, 50)
    if value not in options:
        raise MessageError(f"{f.where}: field {name!r} = {brief(value)} is not one of {options}")
    return kind(value)


def nested(f: Fields, name: str, build: Callable[[Any], T]) -> T:
    """A map field turned into a kernel value whose own checks raise InputError."""
    return built(f"{f.where}.{name}", f.map(name).data, build)


def built(where: str, data: Any, build: Callable[[Any], T]) -> T:
    """``build(data)``, its InputError (or any failure) a MessageError naming ``where``."""
    try:
        return build(data)
    except MessageError:
        raise
    except InputError as exc:
        raise MessageError(f"{where}: {exc}") from None
    except Exception as exc:  # whatever a foreign map makes a parser trip on
        raise MessageError(f"{where}: unreadable ({type(exc).__name__})") from None


@dataclass(frozen=True)
class Trial:
    """One validation trial: the stage (0 = first after the primary), the speed it was
    played at, its scenario (trial 0 is the stage's unperturbed one) and the episode the
    stage's engine played."""

    stage: int
    trial: int
    engine: Engine
    scenario: Scenario
    episode: Episode
    speed: float = 1.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "stage": self.stage,
            "trial": self.trial,
            "speed": self.speed,
            "engine": self.engine,
            "scenario": self.scenario.to_dict(),
            "episode": self.episode.to_dict(),
        }

    @classmethod
    def from_fields(cls, f: Fields) -> Trial:
        return cls(
            stage=f.int("stage", 0, 1000),
            trial=f.int("trial", 0, 10_000),
            speed=f.float("speed", 1e-3, 1.0) if f.optional("speed") else 1.0,
            engine=choice(f, "engine", ENGINES, Engine),
            scenario=nested(f, "scenario", Scenario.from_dict),
            episode=nested(f, "episode", Episode.from_dict),
        )


@dataclass(frozen=True)
class ExecutionRecord:
    """One execution of the candidate on a robot, as the evolver stored its outcome."""

    id: str
    robot: str
    target: Target
    speed: float
    state: ExecutionState
    started: float
    #: Why it fell or was aborted ("" otherwise), and how far it got (0..1).
    reason: str = ""
    progress: float = 0.0
    summary: Summary = field(default_factory=Summary)

    def to_dict(self) -> dict[str, Any]:
        summary = self.summary.to_dict() | {"reason": self.reason, "progress": self.progress}
        return {
            "id": self.id,
            "robot": self.robot,
            "target": self.target,
            "speed": self.speed,
            "state": self.state,
            "started": self.started,
            "summary": summary,
        }

    @classmethod
    def from_fields(cls, f: Fields) -> ExecutionRecord:
        return cls(
            id=f.str("id", 200),
            robot=f.str("robot", 200),
            target=choice(f, "target", TARGETS, Target),
            speed=f.float("speed", 0.0, 1.0),
            state=choice(f, "state", EXECUTION_STATES, ExecutionState),
            started=f.float("started", 0.0),
            **summary_parts(f.map("summary")),
        )


def summary_parts(s: Fields) -> dict[str, Any]:
    """An execution's ``reason``, ``progress`` and ``summary`` from its summary map (the
    first two optional), as :class:`ExecutionRecord` takes them."""
    return {
        "reason": s.str("reason") if s.optional("reason") else "",
        "progress": s.float("progress", 0.0, 1.0) if s.optional("progress") else 0.0,
        "summary": Summary.from_fields(s),
    }


@dataclass(frozen=True)
class Transition:
    """One step of the candidate's life cycle, with its time, cause and actor."""

    time: float
    #: The state before ("" for the first, when the candidate was made).
    source: str
    to: CandidateState
    cause: str
    actor: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "time": self.time,
            "from": self.source,
            "to": self.to,
            "cause": self.cause,
            "actor": self.actor,
        }

    @classmethod
    def from_fields(cls, f: Fields) -> Transition:
        source = f.str("from", 50)
        if source and source not in CANDIDATE_STATES:
            raise MessageError(f"{f.where}: field 'from' = {brief(source)} is not a state")
        return cls(
            time=f.float("time", 0.0),
            source=source,
            to=choice(f, "to", CANDIDATE_STATES, CandidateState),
            cause=f.str("cause"),
            actor=f.str("actor", 200),
        )
