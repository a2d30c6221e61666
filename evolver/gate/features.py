"""What the transfer predictor learns from: features per (candidate, speed) taken only
from what the gate measured and stored (its trials, its verdict's reference and
predicted ball travel, the primary engine's own play), never from a reality; and the
labelled rows, one per outcome "reality" gave: a study play (transferred or not, by
the one definition in :func:`models.gate.rules.outcome`) or a robot's execution
(transferred = 1, fell = 0, the robot's name as the reality). The daemon reads them to
apply a stored model (its predictor stage, a listing for a robot); the lab, to fit one."""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from evolver.gate.tables import Candidate, GateStore
from evolver.search.evolution import nominal_key
from models.errors import InputError
from models.gate.rules import MIN_KICK_M, outcome
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.task.path import disagreement, min_margin
from models.vocab import ExecutionState, KickOutcome, Verdict
from models.wire.candidate_records import Trial

#: The features, in the order of a feature vector. ``nan`` where one is not measured
#: (the primary's play is stored only at the speed evolution played); the model fills
#: such a gap with its training mean.
FEATURES = (
    "speed",
    "fitness_median_rel",  # median perturbed trial fitness / the verdict's reference
    "fitness_min_rel",
    "fitness_std_rel",
    "fall_fraction",  # over every trial at this speed, the nominal one included
    "tilt_median_deg",
    "tilt_max_deg",
    "nominal_ball_dx",  # the validating engine's unperturbed ball travel (m)
    "ball_median_rel",  # median perturbed ball travel / the nominal's
    "ball_iqr_rel",  # its interquartile spread / the nominal's
    "ball_dy_median_abs",  # how far sideways the ball goes (m)
    "envelope_transfer",  # share of perturbed trials that meet the transfer definition
    "engines_ball_ratio",  # validating / primary engine ball travel, at evolution's speed
    "engines_fitness_ratio",  # validating / primary engine fitness, at evolution's speed
    "support_margin_nominal",  # the unperturbed play's closest approach to tipping (m)
    "support_margin_median",  # the perturbed trials' median of theirs
    "engines_com_rms",  # the engines' centre-of-mass tracks apart, at evolution's speed (m)
    "engines_tilt_rms",  # their torso tilts apart, the same (deg)
)
#: Ratios are clipped: a nominal kick of a few millimetres makes them meaningless beyond.
RATIO_CLIP = 5.0


@dataclass(frozen=True)
class Sample:
    """One labelled outcome: where it comes from, what the gate measured, what happened."""

    store: str
    candidate: str
    motion_hash: str
    speed: float
    reality: str
    features: tuple[float, ...]
    transferred: bool
    #: The fixed rule's prediction: the gate's verdict at this speed is ``validated``.
    validated: bool


def _ratio(top: float, bottom: float) -> float:
    return float(np.clip(top / max(abs(bottom), MIN_KICK_M), -RATIO_CLIP, RATIO_CLIP))


def _primary_nominal(store: GateStore, config: RunConfig | None, c: Candidate) -> Episode | None:
    """The primary engine's unperturbed play of the candidate, when evolution stored one
    with the gate's settle (as :meth:`evolver.gate.validation.Validation.primary_kick` reads it)."""
    if config is None or config.settle_s != config.gate.settle_s:
        return None
    key = nominal_key(config, c.motion_hash)
    return store.store.cached({key}).get(key)


def speed_features(
    speed: float,
    trials: list[Trial],
    reference_fitness: float,
    predicted_ball_dx: float,
    engines: tuple[float, float, float, float],
) -> tuple[float, ...]:
    """The feature vector of one speed from its trials (trial 0 of each stage is the
    unperturbed one) and the engines' agreement (:func:`_engines`)."""
    episodes = [t.episode for t in trials]
    perturbed = [t.episode for t in trials if t.trial > 0] or episodes
    fitness = np.array([e.fitness for e in perturbed]) / max(abs(reference_fitness), 1e-9)
    ball = np.array([e.ball_dx for e in perturbed])
    q25, q75 = np.percentile(ball, [25, 75])
    tilts = [e.max_tilt for e in episodes]
    kicked = [outcome(e, predicted_ball_dx) == KickOutcome.TRANSFERRED for e in perturbed]
    nominal = [t.episode for t in trials if t.trial == 0] or episodes
    return (
        speed,
        float(np.median(fitness)),
        float(fitness.min()),
        float(fitness.std()),
        float(np.mean([e.fell for e in episodes])),
        float(np.median(tilts)),
        float(max(tilts)),
        predicted_ball_dx,
        _ratio(float(np.median(ball)), predicted_ball_dx),
        _ratio(float(q75 - q25), predicted_ball_dx),
        float(np.median([abs(e.ball_dy) for e in perturbed])),
        float(np.mean(kicked)),
        engines[0],
        engines[1],
        min_margin(nominal[0].path),
        _median([min_margin(e.path) for e in perturbed]),
        engines[2],
        engines[3],
    )


def _median(values: list[float]) -> float:
    """The median of the known values (nan for an episode stored without a path)."""
    known = [v for v in values if not math.isnan(v)]
    return float(np.median(known)) if known else math.nan


def _engines(
    store: GateStore, config: RunConfig | None, c: Candidate, trials: Sequence[Trial]
) -> tuple[float, float, float, float]:
    """The two engines' agreement where both played the motion unperturbed (evolution's
    speed, the gate's first stage against the primary's stored play): their ball travel
    and fitness ratios, and how far apart their centre-of-mass and tilt paths ran."""
    primary = _primary_nominal(store, config, c)
    if config is None or primary is None:
        return math.nan, math.nan, math.nan, math.nan
    first = [t.episode for t in trials if t.stage == 0 and t.trial == 0 and t.speed == config.speed]
    if not first:
        return math.nan, math.nan, math.nan, math.nan
    return (
        _ratio(first[0].ball_dx, primary.ball_dx),
        float(np.clip(first[0].fitness / max(primary.fitness, 1e-9), 0.0, RATIO_CLIP)),
        *disagreement(first[0].path, primary.path),
    )


def config_of(store: GateStore) -> RunConfig | None:
    record = store.store.run()
    if record is None:
        return None
    try:
        return RunConfig.from_dict(record.config)
    except InputError:  # a store of an older layout: no primary features, the rest stand
        return None


#: What :func:`candidate_features` gives: per (candidate, speed), features and verdict.
Features = dict[tuple[str, float], tuple[tuple[float, ...], bool]]


def candidate_features(store: GateStore, only: Collection[str] | None = None) -> Features:
    """Per (candidate, speed the gate judged): its features and whether it was validated;
    of the ``only`` candidates, if given."""
    config = config_of(store)
    out: Features = {}
    for c in store.all():
        if only is not None and c.id not in only:
            continue
        trials = store.trials(c.id)
        for v in store.speeds(c.id):
            if v.verdict is None:
                continue
            row = features_at(
                store, config, c, trials, v.speed, v.reference_fitness, v.predicted_ball_dx
            )
            if row is not None:
                out[(c.id, v.speed)] = (row, v.verdict == Verdict.VALIDATED)
    return out


def features_at(
    store: GateStore,
    config: RunConfig | None,
    c: Candidate,
    trials: Sequence[Trial],
    speed: float,
    reference_fitness: float,
    predicted_ball_dx: float,
) -> tuple[float, ...] | None:
    """One (candidate, speed)'s feature vector from its stored trials (None: none at that
    speed): what the study's rows and the gate's predictor stage both read."""
    at = [t for t in trials if t.speed == speed]
    if not at:
        return None
    engines = _engines(store, config, c, trials)
    return speed_features(speed, at, reference_fitness, predicted_ball_dx, engines)


def samples(
    store: GateStore, name: str, reality: str | None = None, features: Features | None = None
) -> list[Sample]:
    """Every labelled outcome of a store (or only those on ``reality``, a robot or a study
    reality): its study plays and its robots' finished executions (an aborted one says
    nothing of transfer and is left out). ``features``: the store's, if already built."""
    hashes = {c.id: c.motion_hash for c in store.all()}
    verdicts = {(cid, v.speed): v for cid in hashes for v in store.speeds(cid)}
    labelled: list[tuple[str, float, str, bool]] = []
    for row in store.studies(reality):
        v = verdicts.get((row.candidate, row.speed))
        if v is not None:
            won = outcome(row.episode, v.predicted_ball_dx) == KickOutcome.TRANSFERRED
            labelled.append((row.candidate, row.speed, row.reality, won))
    for cid in hashes:
        for x in store.executions(cid):
            finished = x.state in (ExecutionState.TRANSFERRED, ExecutionState.FELL)
            if finished and reality in (None, x.robot):
                labelled.append((cid, x.speed, x.robot, x.state == ExecutionState.TRANSFERRED))
    if features is None:
        features = candidate_features(store, {cid for cid, *_ in labelled})
    out = []
    for cid, speed, reality, won in labelled:
        known = features.get((cid, speed))
        if known is not None:
            out.append(Sample(name, cid, hashes[cid], speed, reality, known[0], won, known[1]))
    return out
