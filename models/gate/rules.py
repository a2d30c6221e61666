"""The gate's rules: its configuration, trial perturbations and the verdict rule.

Verdicts (the paper's three classes), over a stage's K trials:

- ``unstable``: more than ``unstable_fraction`` of the trials fall;
- ``marginal``: at least one trial falls, or a trial tilts the torso past
  ``instability_tilt_deg``, or the median trial fitness is below ``hold_ratio``
  of the primary fitness, or the median trial moves the ball less than
  ``kick_share`` of the stage's unperturbed trial (the kick does not hold up: the
  definition of a transfer, :data:`TRANSFER_SHARE`, checked under the envelope), or
  the unperturbed trial kicks less than ``kick_share`` of what the primary engine's
  own play of the motion did (where it played at that speed: the engines disagree);
- ``validated``: none of these.
"""

from __future__ import annotations

import hashlib
import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from models.checks import integer, number
from models.errors import InputError
from models.gate.tickets import MAX_TTL_S
from models.motion.speed import SETTLE_S
from models.task.episode import Episode
from models.task.scenario import MIN_FLOOR_STIFFNESS, Scenario
from models.task.settings import CONE_MODELS
from models.vocab import ENGINES, STAGE_KINDS, Engine, KickOutcome, StageKind, Verdict


@dataclass(frozen=True)
class Perturbation:
    """What varies between real NAOs and the floors they play on: each trial draws from
    every range (uniformly; the floor's stiffness log-uniformly; the tilt up to its
    bound, in any direction), seeded per candidate, stage and trial, and the trials take
    the friction models in turn (so K >= 2 trials meet both). The defaults are estimates
    of that variation (the README's gate section gives them with their reasons); the gate
    never reads a reality file."""

    friction: tuple[float, float] = (0.6, 1.3)
    ball_friction: tuple[float, float] = (0.7, 1.3)
    ball_rolling: tuple[float, float] = (0.5, 2.5)
    mass_scale: tuple[float, float] = (0.97, 1.08)
    mass_jitter: float = 0.05
    com_jitter: float = 0.003
    ball_offset: float = 0.01
    latency: tuple[float, float] = (0.0, 0.05)
    stiffness_scale: tuple[float, float] = (0.6, 1.1)
    damping_scale: tuple[float, float] = (0.8, 1.6)
    torque_scale: tuple[float, float] = (0.7, 1.0)
    backlash: tuple[float, float] = (0.0, 0.03)
    floor_stiffness: tuple[float, float] = (5e4, 5e6)
    floor_tilt: float = 1.0
    #: The friction models the trials take in turn (empty: the stage engine's own): a real
    #: floor's friction is neither cone, so a verdict must hold under both.
    friction_cones: tuple[str, ...] = ("pyramidal", "elliptic")

    def __post_init__(self) -> None:
        for name in RANGES:
            lo, hi = _pair(f"gate.perturb.{name}", getattr(self, name))
            if lo > hi:
                raise InputError(f"gate.perturb.{name}: [{lo}, {hi}] is not a range")
            object.__setattr__(self, name, (lo, hi))
        lo, hi = _pair("gate.perturb.floor_stiffness", self.floor_stiffness, 1e9)
        object.__setattr__(self, "floor_stiffness", (lo, hi))
        if lo > hi or lo < MIN_FLOOR_STIFFNESS or hi > 1e9:
            raise InputError(
                f"gate.perturb.floor_stiffness: [{lo:g}, {hi:g}] must be a range within "
                f"[{MIN_FLOOR_STIFFNESS:g}, 1e9] N/m"
            )
        number("gate.perturb.mass_jitter", self.mass_jitter, 0.0, 0.5)
        number("gate.perturb.com_jitter", self.com_jitter, 0.0, 0.05)
        number("gate.perturb.ball_offset", self.ball_offset, 0.0, 0.2)
        number("gate.perturb.floor_tilt", self.floor_tilt, 0.0, 10.0)
        cones = self.friction_cones
        if not isinstance(cones, list | tuple) or not all(c in CONE_MODELS for c in cones):
            raise InputError(
                f"gate.perturb.friction_cones: {cones!r} must be a list of {CONE_MODELS}"
            )
        object.__setattr__(self, "friction_cones", tuple(cones))

    def trial(self, candidate: str, stage: int, trial: int) -> Scenario:
        digest = hashlib.sha256(f"{candidate}/{stage}/{trial}".encode()).digest()
        seed = int.from_bytes(digest[:8], "big") >> 1
        rng = np.random.default_rng(seed)
        drawn = {name: float(rng.uniform(*getattr(self, name))) for name in RANGES}
        k_lo, k_hi = np.log(self.floor_stiffness)
        return Scenario(
            **drawn,
            mass_jitter=self.mass_jitter,
            com_jitter=self.com_jitter,
            ball_offset=(
                float(rng.uniform(-1, 1) * self.ball_offset),
                float(rng.uniform(-1, 1) * self.ball_offset),
            ),
            floor_stiffness=float(np.exp(rng.uniform(k_lo, k_hi))),
            floor_tilt=float(rng.uniform(0.0, self.floor_tilt)),
            floor_tilt_dir=float(rng.uniform(-180.0, 180.0)),
            friction_cone=self.friction_cones[trial % len(self.friction_cones)]
            if self.friction_cones
            else "",
            seed=seed,
        )


#: The perturbations drawn uniformly from a [low, high] range.
RANGES = (
    "friction", "ball_friction", "ball_rolling", "mass_scale", "latency",
    "stiffness_scale", "damping_scale", "torque_scale", "backlash",
)  # fmt: skip


def _pair(name: str, value: Any, top: float = 10.0) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise InputError(f"{name}: must be [low, high]")
    return number(name, value[0], 0.0, top), number(name, value[1], 0.0, top)


#: A kick transfers when the robot stays up and moves the ball forward at least this
#: share of the travel the validating engine predicted (docs/reference/gate.md, "What
#: transferred means"); the study judges realities by it and the gate's trials must hold it.
TRANSFER_SHARE = 0.5
#: Less forward ball travel than this (m) is no kick at all, whatever was predicted.
MIN_KICK_M = 0.01


def outcome(e: Episode, predicted_ball_dx: float) -> KickOutcome:
    """``fell``, ``transferred`` or ``no_kick``: the one definition of a transfer."""
    if e.fell:
        return KickOutcome.FELL
    wanted = max(TRANSFER_SHARE * predicted_ball_dx, MIN_KICK_M)
    return KickOutcome.TRANSFERRED if e.ball_dx >= wanted else KickOutcome.NO_KICK


@dataclass(frozen=True)
class Thresholds:
    trials: int = 5
    unstable_fraction: float = 0.5
    instability_tilt_deg: float = 30.0
    hold_ratio: float = 0.6
    kick_share: float = TRANSFER_SHARE

    def __post_init__(self) -> None:
        integer("gate.trials", self.trials, 1, 100)
        number("gate.unstable_fraction", self.unstable_fraction, 0.0, 1.0)
        number("gate.instability_tilt_deg", self.instability_tilt_deg, 1.0, 90.0)
        number("gate.hold_ratio", self.hold_ratio, 0.0, 10.0)
        number("gate.kick_share", self.kick_share, 0.0, 1.0)


@dataclass(frozen=True)
class Stage:
    """One stage a candidate must pass after the primary: an engine (and its
    perturbations), or, after the engines, the transfer predictor (``kind = "predictor"``:
    the store's latest model must give P(transfer) of at least ``threshold``)."""

    engine: str = Engine.MUJOCO
    perturb: Perturbation = field(default_factory=Perturbation)
    kind: str = StageKind.ENGINE
    threshold: float = 0.5

    def __post_init__(self) -> None:
        if self.kind not in STAGE_KINDS:
            raise InputError(f"gate.stages.kind: {self.kind!r} is not one of {STAGE_KINDS}")
        number("gate.stages.threshold", self.threshold, 0.0, 1.0)
        if self.engine not in ENGINES:
            raise InputError(f"gate.stages.engine: {self.engine!r} is not one of {ENGINES}")
        if self.engine == Engine.BULLET and self.perturb.com_jitter:
            raise InputError(
                "gate.stages.perturb.com_jitter: a PyBullet stage cannot move centres of mass "
                "(set it to 0 there)"
            )


@dataclass(frozen=True)
class GateConfig:
    #: Primary fitness a generation's best needs to become a candidate.
    threshold: float = 1000.0
    #: When evolution ends, the repertoire's best this many elites at or above the
    #: threshold become candidates too, validated like the generations' bests.
    elites: int = 200
    thresholds: Thresholds = field(default_factory=Thresholds)
    #: The validation chain after the primary engine, in order.
    stages: tuple[Stage, ...] = (Stage(),)
    #: Local validator workers per stage engine that the evolver starts.
    validator_workers: int = 1
    ticket_ttl_s: float = 600.0
    max_speed: float = 1.0
    #: The speeds validated (each plays the whole motion, then ``settle_s`` held): an
    #: operator is offered, and a ticket signed, only for a speed validated here.
    speeds: tuple[float, ...] = (0.25, 0.5, 1.0)
    settle_s: float = SETTLE_S
    #: The speed ramp per robot (models.gate.ramp); empty: every validated speed at once.
    ramp: tuple[float, ...] = (0.25, 0.5, 1.0)

    def __post_init__(self) -> None:
        number("gate.threshold", self.threshold, 0.0, 1e9)
        speeds = tuple(sorted({number("gate.speeds", s, 0.01, 1.0) for s in self.speeds}))
        if not speeds:
            raise InputError("gate.speeds: at least one speed is needed")
        object.__setattr__(self, "speeds", speeds)
        ramp = tuple(sorted({number("gate.ramp", s, 0.01, 1.0) for s in self.ramp}))
        object.__setattr__(self, "ramp", ramp)
        number("gate.settle_s", self.settle_s, 0.0, 60.0)
        integer("gate.validator_workers", self.validator_workers, 0, 256)
        integer("gate.elites", self.elites, 0, 100_000)
        number("gate.ticket_ttl_s", self.ticket_ttl_s, 1.0, MAX_TTL_S)
        number("gate.max_speed", self.max_speed, 0.01, 1.0)
        if not self.stages or self.stages[0].kind != StageKind.ENGINE:
            raise InputError("gate.stages: the first validation stage must be an engine")
        object.__setattr__(self, "stages", tuple(self.stages))

    @property
    def engines(self) -> tuple[str, ...]:
        """The engines the stages play on, each once, in order (the pools to start)."""
        return tuple(dict.fromkeys(s.engine for s in self.stages if s.kind == StageKind.ENGINE))


@dataclass(frozen=True)
class StageVerdict:
    """One stage's verdict over its trials, with the reason an operator reads."""

    verdict: Verdict
    reason: str
    falls: int
    trials: int


def classify(
    primary_fitness: float,
    trials: list[Episode],
    t: Thresholds,
    predicted_ball_dx: float | None = None,
    primary_ball_dx: float | None = None,
) -> StageVerdict:
    """The paper's three classes from one stage's trials (see the module docstring);
    ``predicted_ball_dx`` is the stage's unperturbed ball travel (no kick rules without),
    ``primary_ball_dx`` the primary engine's at this speed (if it played it)."""
    n = len(trials)
    if n == 0:
        raise InputError("no trials to classify")
    falls = sum(e.fell for e in trials)
    if falls > t.unstable_fraction * n:
        return StageVerdict(Verdict.UNSTABLE, f"{falls} of {n} trials fell", falls, n)
    if falls:
        return StageVerdict(Verdict.MARGINAL, f"{falls} of {n} trials fell", falls, n)
    worst_tilt = max(e.max_tilt for e in trials)
    if worst_tilt > t.instability_tilt_deg:
        return StageVerdict(
            Verdict.MARGINAL,
            f"torso tilted {worst_tilt:.0f} deg (limit {t.instability_tilt_deg:.0f})",
            falls,
            n,
        )
    median = statistics.median(e.fitness for e in trials)
    if median < t.hold_ratio * primary_fitness:
        return StageVerdict(
            Verdict.MARGINAL,
            f"median fitness {median:.0f} is below {t.hold_ratio:.0%} of the "
            f"primary {primary_fitness:.0f}",
            falls,
            n,
        )
    kick = statistics.median(e.ball_dx for e in trials)
    if predicted_ball_dx is not None and predicted_ball_dx < MIN_KICK_M:
        return StageVerdict(
            Verdict.MARGINAL,
            f"no kick: the unperturbed trial moves the ball {predicted_ball_dx:.2f} m",
            falls,
            n,
        )
    if (
        predicted_ball_dx is not None
        and primary_ball_dx is not None
        and predicted_ball_dx < t.kick_share * primary_ball_dx
    ):
        return StageVerdict(
            Verdict.MARGINAL,
            f"the engines disagree on the kick: the unperturbed trial moves the ball "
            f"{predicted_ball_dx:.2f} m, the primary engine {primary_ball_dx:.2f} m",
            falls,
            n,
        )
    if predicted_ball_dx is not None and kick < t.kick_share * predicted_ball_dx:
        return StageVerdict(
            Verdict.MARGINAL,
            f"the kick does not hold: median ball travel {kick:.2f} m is below "
            f"{t.kick_share:.0%} of the unperturbed {predicted_ball_dx:.2f} m",
            falls,
            n,
        )
    return StageVerdict(
        Verdict.VALIDATED, f"no falls in {n} trials, median fitness {median:.0f}", falls, n
    )
