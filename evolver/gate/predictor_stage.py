"""The gate's predictor stage (``[[gate.stages]] kind = "predictor"``): after the engine
stages, a speed they validated stays validated only if the store's latest transfer
predictor (``dualsim-lab predictor``) gives it a probability of transfer of at least
the stage's threshold. Without a usable model the speed is marginal, and says why: a
gate that asks for the predictor never passes a candidate without it.

The model is learnt from outcomes on realities; judge a gate with this stage only on
realities its model was not trained on.
"""

from __future__ import annotations

import numpy as np

from evolver.gate.features import FEATURES, config_of, features_at
from evolver.gate.predictor_store import ModelStore
from evolver.gate.tables import Candidate, GateStore
from models.gate.rules import Stage
from models.gate.speeds import SpeedVerdict
from models.vocab import Verdict


def predictor_verdict(
    store: GateStore,
    c: Candidate,
    speed: float,
    stage: Stage,
    where: str,
    reference_fitness: float,
    predicted_ball_dx: float,
) -> SpeedVerdict:
    """The predictor stage's verdict at ``speed`` on the trials the engines stored."""

    def verdict(passed: bool, why: str) -> SpeedVerdict:
        judged = Verdict.VALIDATED if passed else Verdict.MARGINAL
        return SpeedVerdict(speed, judged, f"{where}: {why}", reference_fitness, predicted_ball_dx)

    stored = ModelStore(store.store).latest()
    if stored is None:
        return verdict(False, "no predictor model in the store (fit one: dualsim-lab predictor)")
    if stored.model.feature_names != FEATURES:
        return verdict(
            False, f"predictor model v{stored.version} has other features (fit it again)"
        )
    row = features_at(
        store, config_of(store), c, store.trials(c.id), speed, reference_fitness, predicted_ball_dx
    )
    if row is None:
        return verdict(False, "no trials at this speed for the predictor to judge")
    p = float(stored.model.probability(np.array([row]))[0])
    passed = p >= stage.threshold
    side = "at least" if passed else "below"
    return verdict(
        passed,
        f"P(transfer) {p:.2f}, {side} {stage.threshold:g} (predictor model v{stored.version})",
    )
