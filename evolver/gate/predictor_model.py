"""The stored transfer predictor as the daemon applies it: a fitted model's probability
of transfer for a feature row, and a robot's shift of it learnt from that robot's own
outcomes. Fitting and judging a model is research (:mod:`lab.predictor`); what the gate
serves needs only these few numbers, evaluated with numpy, so the evolver never imports
scikit-learn.

The model is a standardised logistic regression (gaps filled with the training mean),
stored as JSON: a handful of numbers, so a store never runs code. A robot's shift
(Koos et al. 2013 learn the transferability from a handful of real trials) is one
number: the shift of the model's logit that best explains the robot's outcomes, its
maximum a posteriori estimate under a normal prior around 0 (the fleet's robot), so a few
outcomes move it a little and many move it as far as they say. Robots differ most in how
often anything transfers on them (a slippery carpet, worn servos), which no gate-side
feature can see.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from evolver.gate.features import FEATURES, Sample
from models.errors import InputError

#: The prior's spread of a robot's shift, in logits (estimated: a robot whose odds of a
#: transfer are e times the fleet's is one standard deviation out).
PRIOR_SD = 1.0


@dataclass(frozen=True)
class Model:
    """A fitted predictor: standardise (gaps to the mean), then the logistic."""

    feature_names: tuple[str, ...]
    means: tuple[float, ...]
    scales: tuple[float, ...]
    coefficients: tuple[float, ...]
    intercept: float
    #: The cut for a yes/no prediction: the training rows' transfer rate (0.5 in models
    #: stored before it was kept).
    threshold: float = 0.5

    def probability(self, rows: np.ndarray) -> np.ndarray:
        """P(transfer) of each feature row."""
        x = np.array(rows, dtype=float).reshape(-1, len(self.feature_names))
        means = np.array(self.means)
        x = np.where(np.isnan(x), means, x)
        z = (x - means) / np.array(self.scales) @ np.array(self.coefficients) + self.intercept
        return 1.0 / (1.0 + np.exp(-z))

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Model:
        try:
            names = tuple(str(n) for n in data["feature_names"])
            vectors = [
                tuple(float(v) for v in data[k]) for k in ("means", "scales", "coefficients")
            ]
            intercept = float(data["intercept"])
            threshold = float(data.get("threshold", 0.5))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"predictor model: unreadable ({exc})") from None
        if any(len(v) != len(names) for v in vectors):
            raise InputError("predictor model: vectors and feature names differ in length")
        means, scales, coefficients = vectors
        return cls(names, means, scales, coefficients, intercept, threshold)


def matrix(samples: Sequence[Sample]) -> tuple[np.ndarray, np.ndarray]:
    """The samples' feature rows and their labels (1: transferred)."""
    x = np.array([s.features for s in samples], dtype=float).reshape(-1, len(FEATURES))
    return x, np.array([s.transferred for s in samples], dtype=int)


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
    """Probabilities ``p`` with their logits moved by ``b``."""
    return 1.0 / (1.0 + np.exp(-(_logit(np.asarray(p, float)) + b)))


def outcome_shift(model: Model, outcomes: Sequence[Sample]) -> float:
    """The shift a robot's labelled ``outcomes`` give ``model`` (0 without any)."""
    if not outcomes:
        return 0.0
    x, y = matrix(outcomes)
    return shift(model.probability(x), y)


def describe(b: float, n: int) -> str:
    """How a robot's shift reads: its odds of a transfer against the fleet's."""
    return f"{n} outcomes on it: odds of a transfer {math.exp(b):.2f}x the fleet's"
