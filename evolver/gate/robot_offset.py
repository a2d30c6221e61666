"""Learning from one robot: the predictor's probabilities shifted by what a robot's own
outcomes say of it (Koos et al. 2013 learn the transferability from a handful of real
trials). Robots differ most in how often anything transfers on them (a slippery carpet,
worn servos), which no gate-side feature can see; one number per robot, the shift of
the model's logit that best explains that robot's outcomes, captures it.

The shift is the maximum a posteriori estimate under a normal prior around 0 (the
fleet's robot), so a few outcomes move it a little and many move it as far as they say.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from evolver.gate.features import Sample
from evolver.gate.predictor import Model, fit, matrix, pooled

#: The prior's spread of a robot's shift, in logits (estimated: a robot whose odds of a
#: transfer are e times the fleet's is one standard deviation out).
PRIOR_SD = 1.0
#: Outcomes revealed per held-out reality in the cross-validation: a morning's work.
REVEALED = 10


def _logit(p: np.ndarray) -> np.ndarray:
    q = np.clip(p, 1e-9, 1 - 1e-9)
    return np.log(q / (1 - q))


def shift(p: np.ndarray, y: np.ndarray, prior_sd: float = PRIOR_SD) -> float:
    """The robot's logit shift from its outcomes ``y`` and the model's ``p`` for them
    (Newton's method on the penalised log-likelihood, which is concave)."""
    z, y = _logit(np.asarray(p, float)), np.asarray(y, float)
    b = 0.0
    for _ in range(100):
        q = 1.0 / (1.0 + np.exp(-(z + b)))
        gradient = float(np.sum(y - q)) - b / prior_sd**2
        curvature = float(np.sum(q * (1 - q))) + 1.0 / prior_sd**2
        step = gradient / curvature
        b += step
        if abs(step) < 1e-10:
            break
    return b


def shifted(p: np.ndarray, b: float) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-(_logit(np.asarray(p, float)) + b)))


def outcome_shift(model: Model, outcomes: Sequence[Sample]) -> float:
    """The shift a robot's labelled ``outcomes`` give ``model`` (0 without any)."""
    if not outcomes:
        return 0.0
    x, y = matrix(outcomes)
    return shift(model.probability(x), y)


def by_reality_after(
    samples: Sequence[Sample], revealed: int = REVEALED, seed: int = 0
) -> dict[str, Any]:
    """Each reality held out in turn, the model trained on the others, then ``revealed``
    of its own outcomes (drawn at random, seeded) shift it; judged on the rest of that
    reality's outcomes."""
    groups = sorted({s.reality for s in samples})
    rng = np.random.default_rng(seed)
    p: list[float] = []
    cut: list[float] = []
    held: list[Sample] = []
    for g in groups:
        train = [s for s in samples if s.reality != g]
        own = [s for s in samples if s.reality == g]
        if not train or len(own) <= revealed:
            continue
        order = rng.permutation(len(own))
        seen = [own[i] for i in order[:revealed]]
        rest = [own[i] for i in order[revealed:]]
        model = fit(train)
        q = shifted(model.probability(matrix(rest)[0]), outcome_shift(model, seen))
        p += q.tolist()
        cut += [model.threshold] * len(rest)
        held += rest
    return pooled(p, cut, held) | {"groups": groups, "revealed": revealed}


def describe(b: float, n: int) -> str:
    """How a robot's shift reads: its odds of a transfer against the fleet's."""
    return f"{n} outcomes on it: odds of a transfer {math.exp(b):.2f}x the fleet's"
