"""The project's words, each declared once: engines, robot targets, the kinds of a gate
stage, the candidate states of the gate's life cycle, the verdicts, the execution states,
the outcomes of a kick, the states of an evolution run and the adaptation study's
orders of play.

They are ``StrEnum`` s, so a member is its own wire and database form (``Verdict.VALIDATED
== "validated"``) and messages, tables and the console need no translation; its repr is
its string's too (``'validated'``), so a message that quotes one with ``!r`` reads the
same whether it was given the member or the string read from a store or a message.
"""

from __future__ import annotations

from enum import StrEnum


class Word(StrEnum):
    """A word of the vocabulary: the base of every enum below."""

    def __repr__(self) -> str:
        return repr(self.value)


class Engine(Word):
    """Physics engines: PyBullet (primary, as the paper's V-REP/Bullet) and MuJoCo
    (validator, as the paper's Webots/ODE)."""

    BULLET = "bullet"
    MUJOCO = "mujoco"


class WorkerRole(Word):
    """What a worker serves: evolution's primary pool, or the gate's validation pools. A
    pool takes only workers of its role, so validation never takes evolution's workers
    (nor evolution validation's), even where a stage plays on the primary's engine."""

    PRIMARY = "primary"
    VALIDATION = "validation"


class Target(Word):
    """What a bridge drives: the mock robot or a real NAO."""

    MOCK = "mock"
    NAO = "nao"


class StageKind(Word):
    """What a gate stage after the primary is: an engine that plays the motion, or the
    transfer predictor (the store's latest model)."""

    ENGINE = "engine"
    PREDICTOR = "predictor"


class Verdict(Word):
    """The paper's three outcome classes of validation."""

    UNSTABLE = "unstable"
    MARGINAL = "marginal"
    VALIDATED = "validated"


class ExecutionState(Word):
    """An execution on a robot: running, then one final state."""

    RUNNING = "running"
    TRANSFERRED = "transferred"
    FELL = "fell"
    ABORTED = "aborted"


class CandidateState(Word):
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


class KickOutcome(Word):
    """What a kick did where it was played (a study's reality, a robot): it stayed up and
    moved the ball as far as predicted, it did not, or the robot fell. The one definition
    is :func:`models.gate.rules.outcome`."""

    TRANSFERRED = "transferred"
    NO_KICK = "no_kick"
    FELL = "fell"


class RunState(Word):
    """An evolution run, in its store and in its status: running, then how it ended
    (``stopped`` early on request, ``finished`` its last generation, or ``failed``)."""

    RUNNING = "running"
    STOPPED = "stopped"
    FINISHED = "finished"
    FAILED = "failed"


class Strategy(Word):
    """An order of a robot's plays in the adaptation study (``dualsim-lab adapt``): the
    model's suggestion, the gate's order (highest GA fitness first), a random order, or
    the gate's prediction alone (highest predicted travel first, nothing learnt)."""

    SUGGEST = "suggest"
    GATE_ORDER = "gate-order"
    RANDOM = "random"
    PRIOR = "prior"


#: How people write the engines' names.
ENGINE_NAMES: dict[str, str] = {Engine.BULLET: "PyBullet", Engine.MUJOCO: "MuJoCo"}
#: Each word set as plain strings, for membership, argparse's choices and messages (a
#: member's repr would name its class: ``<Engine.BULLET: 'bullet'>``).
ENGINES: tuple[str, ...] = tuple(e.value for e in Engine)
WORKER_ROLES: tuple[str, ...] = tuple(r.value for r in WorkerRole)
TARGETS: tuple[str, ...] = tuple(t.value for t in Target)
VERDICTS: tuple[str, ...] = tuple(v.value for v in Verdict)
EXECUTION_STATES: tuple[str, ...] = tuple(s.value for s in ExecutionState)
FINAL_EXECUTION_STATES: tuple[str, ...] = tuple(
    s.value for s in ExecutionState if s != ExecutionState.RUNNING
)
CANDIDATE_STATES: tuple[str, ...] = tuple(s.value for s in CandidateState)
KICK_OUTCOMES: tuple[str, ...] = tuple(o.value for o in KickOutcome)
STAGE_KINDS: tuple[str, ...] = tuple(k.value for k in StageKind)
