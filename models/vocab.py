"""The project's words, each declared once: engines, robot targets, the candidate states of
the gate's life cycle, the verdicts and the execution states.

They are ``StrEnum`` s, so a member is its own wire and database form (``Verdict.VALIDATED
== "validated"``) and messages, tables and the console need no translation.
"""

from __future__ import annotations

from enum import StrEnum


class Engine(StrEnum):
    """Physics engines: PyBullet (primary, as the paper's V-REP/Bullet) and MuJoCo
    (validator, as the paper's Webots/ODE)."""

    BULLET = "bullet"
    MUJOCO = "mujoco"


class Target(StrEnum):
    """What a bridge drives: the mock robot or a real NAO."""

    MOCK = "mock"
    NAO = "nao"


class Verdict(StrEnum):
    """The paper's three outcome classes of validation."""

    UNSTABLE = "unstable"
    MARGINAL = "marginal"
    VALIDATED = "validated"


class ExecutionState(StrEnum):
    """An execution on a robot: running, then one final state."""

    RUNNING = "running"
    TRANSFERRED = "transferred"
    FELL = "fell"
    ABORTED = "aborted"


class CandidateState(StrEnum):
    """A candidate's place in the gate's life cycle (:mod:`models.gate.lifecycle`)."""

    EVOLVED = "evolved"
    VALIDATING = "validating"
    UNSTABLE = "unstable"
    MARGINAL = "marginal"
    VALIDATED = "validated"
    APPROVED = "approved"
    EXECUTING = "executing"
    TRANSFERRED = "transferred"
    FELL = "fell"
    ABORTED = "aborted"
    REJECTED = "rejected"


#: How people write the engines' names.
ENGINE_NAMES: dict[str, str] = {Engine.BULLET: "PyBullet", Engine.MUJOCO: "MuJoCo"}
ENGINES: tuple[str, ...] = tuple(Engine)
TARGETS: tuple[str, ...] = tuple(Target)
VERDICTS: tuple[str, ...] = tuple(Verdict)
EXECUTION_STATES: tuple[str, ...] = tuple(ExecutionState)
FINAL_EXECUTION_STATES: tuple[str, ...] = tuple(s for s in ExecutionState if s != "running")
CANDIDATE_STATES: tuple[str, ...] = tuple(CandidateState)
