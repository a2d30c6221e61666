"""The gate's rules: its configuration, trial perturbations and the verdict rule.

Verdicts (the paper's three classes), over a stage's K trials:

- ``unstable``: more than ``unstable_fraction`` of the trials fall;
- ``marginal``: at least one trial falls, or a trial tilts the torso past
  ``instability_tilt_deg``, or the median trial fitness is below ``hold_ratio``
  of the primary fitness (the kick does not hold up);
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
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.vocab import ENGINES, Verdict


@dataclass(frozen=True)
class Perturbation:
    """Uniform ranges each trial draws from (seeded per candidate and trial)."""

    friction: tuple[float, float] = (0.8, 1.2)
    mass_scale: tuple[float, float] = (0.95, 1.05)
    mass_jitter: float = 0.03
    ball_offset: float = 0.01
    latency: tuple[float, float] = (0.0, 0.03)

    def __post_init__(self) -> None:
        for name in ("friction", "mass_scale", "latency"):
            lo, hi = _pair(f"gate.perturb.{name}", getattr(self, name))
            if lo > hi:
                raise InputError(f"gate.perturb.{name}: [{lo}, {hi}] is not a range")
            object.__setattr__(self, name, (lo, hi))
        number("gate.perturb.mass_jitter", self.mass_jitter, 0.0, 0.5)
        number("gate.perturb.ball_offset", self.ball_offset, 0.0, 0.2)

    def trial(self, candidate: str, stage: int, trial: int) -> Scenario:
        digest = hashlib.sha256(f"{candidate}/{stage}/{trial}".encode()).digest()
        seed = int.from_bytes(digest[:8], "big") >> 1
        rng = np.random.default_rng(seed)
        return Scenario(
            friction=float(rng.uniform(*self.friction)),
            mass_scale=float(rng.uniform(*self.mass_scale)),
            mass_jitter=self.mass_jitter,
            ball_offset=(
                float(rng.uniform(-1, 1) * self.ball_offset),
                float(rng.uniform(-1, 1) * self.ball_offset),
            ),
            latency=float(rng.uniform(*self.latency)),
            seed=seed,
        )


def _pair(name: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise InputError(f"{name}: must be [low, high]")
    return number(name, value[0], 0.0, 10.0), number(name, value[1], 0.0, 10.0)


@dataclass(frozen=True)
class Thresholds:
    trials: int = 5
    unstable_fraction: float = 0.5
    instability_tilt_deg: float = 30.0
    hold_ratio: float = 0.6

    def __post_init__(self) -> None:
        integer("gate.trials", self.trials, 1, 100)
        number("gate.unstable_fraction", self.unstable_fraction, 0.0, 1.0)
        number("gate.instability_tilt_deg", self.instability_tilt_deg, 1.0, 90.0)
        number("gate.hold_ratio", self.hold_ratio, 0.0, 10.0)


@dataclass(frozen=True)
class Stage:
    """One engine (and its perturbations) a candidate must pass after the primary."""

    engine: str = "mujoco"
    perturb: Perturbation = field(default_factory=Perturbation)

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise InputError(f"gate.stages.engine: {self.engine!r} is not one of {ENGINES}")


@dataclass(frozen=True)
class GateConfig:
    #: Primary fitness a generation's best needs to become a candidate.
    threshold: float = 1000.0
    thresholds: Thresholds = field(default_factory=Thresholds)
    #: The validation chain after the primary engine, in order.
    stages: tuple[Stage, ...] = (Stage(),)
    #: Local validator workers per stage engine that the evolver starts.
    validator_workers: int = 1
    ticket_ttl_s: float = 600.0
    max_speed: float = 1.0

    def __post_init__(self) -> None:
        number("gate.threshold", self.threshold, 0.0, 1e9)
        integer("gate.validator_workers", self.validator_workers, 0, 256)
        number("gate.ticket_ttl_s", self.ticket_ttl_s, 1.0, 86_400.0)
        number("gate.max_speed", self.max_speed, 0.01, 1.0)
        if not self.stages:
            raise InputError("gate.stages: at least one validation stage is needed")
        object.__setattr__(self, "stages", tuple(self.stages))


@dataclass(frozen=True)
class StageVerdict:
    """One stage's verdict over its trials, with the reason an operator reads."""

    verdict: Verdict
    reason: str
    falls: int
    trials: int


def classify(primary_fitness: float, trials: list[Episode], t: Thresholds) -> StageVerdict:
    """The paper's three classes from one stage's trials (see the module docstring)."""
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
    return StageVerdict(
        Verdict.VALIDATED, f"no falls in {n} trials, median fitness {median:.0f}", falls, n
    )
