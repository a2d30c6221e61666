"""The transfer predictor (Koos et al. 2013, the transferability approach): the
probability that a candidate transfers at a speed, learned from every outcome stored
(study plays, robot executions) on the features the gate measured
(:mod:`evolver.gate.features`), against the fixed rule "validated transfers". This is
the fitting and its cross-validation, research the daemon never runs; the model it
makes (:class:`evolver.gate.predictor_model.Model`) is what the gate applies.

The model is scikit-learn's L2-regularised logistic regression on standardised
features (gaps filled with the training mean). Why: the data are few distinct feature
rows (one per candidate and speed, a few dozen per run) repeated over many realities,
so a model with one weight per feature is what they can support, where trees or
boosting would memorise the candidates; its probabilities are calibrated by
construction (the loss is the log-likelihood), so ``p`` can be read as a transfer rate;
and it is a handful of numbers, stored as JSON and evaluated without scikit-learn.
The classes are not reweighted (that would trade the calibration away); a yes/no
prediction is ``p`` at least the training rows' transfer rate, the cut that balances the
two classes' errors for calibrated probabilities whatever that rate is.
scikit-learn is imported only where a model is fitted or scored, here in the lab: the
evolver, which at most applies a stored model, starts a second sooner without it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from evolver.gate.features import FEATURES, Sample
from evolver.gate.predictor_model import Model, matrix
from models.errors import InputError

#: The regularisation strength: scikit-learn's default, not tuned on any study.
C = 1.0
#: Fewer labelled rows than this give no figures (a fold's AUC would be noise).
MIN_ROWS = 20
#: The calibration table's bins of predicted probability.
BINS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)


def fit(samples: Sequence[Sample]) -> Model:
    """The predictor fitted on these outcomes. With one class only there is nothing to
    separate: every row then gets the observed rate (Laplace-smoothed)."""
    if not samples:
        raise InputError("predictor: no labelled outcomes to train on")
    x, y = matrix(samples)
    known = ~np.isnan(x)
    means = np.nansum(x, axis=0) / np.maximum(known.sum(axis=0), 1)  # 0 where none known
    x = np.where(np.isnan(x), means, x)
    scales = x.std(axis=0)
    scales[scales == 0] = 1.0
    from sklearn.linear_model import LogisticRegression

    if len(set(y.tolist())) < 2:
        rate = (y.sum() + 0.5) / (len(y) + 1.0)
        coef, intercept = np.zeros(len(FEATURES)), math.log(rate / (1 - rate))
        cut = 0.5  # every row gets ``rate``: the class seen, whichever it is
    else:
        lr = LogisticRegression(C=C, max_iter=5000).fit((x - means) / scales, y)
        coef, intercept = lr.coef_[0], float(lr.intercept_[0])
        cut = float(y.mean())
    return Model(
        FEATURES,
        tuple(means.tolist()),
        tuple(scales.tolist()),
        tuple(float(c) for c in coef),
        float(intercept),
        cut,
    )


def calibration(p: np.ndarray, y: np.ndarray) -> list[dict[str, Any]]:
    """Per bin of predicted probability: rows, mean prediction, observed transfer rate."""
    out = []
    for k, (lo, hi) in enumerate(itertools.pairwise(BINS)):
        inside = (p >= lo) & ((p < hi) if k < len(BINS) - 2 else (p <= hi))
        n = int(inside.sum())
        out.append(
            {
                "low": lo,
                "high": hi,
                "count": n,
                "mean_predicted": float(p[inside].mean()) if n else None,
                "observed_rate": float(y[inside].mean()) if n else None,
            }
        )
    return out


def metrics(
    p: np.ndarray, y: np.ndarray, rule: np.ndarray, cut: np.ndarray | float = 0.5
) -> dict[str, Any]:
    """The predictor's AUC and balanced accuracy at p >= ``cut`` (per row: each row's
    model's) and the fixed rule's balanced accuracy, on the same rows; figures are null
    (with the reason) when the rows cannot give them."""
    from sklearn.metrics import balanced_accuracy_score, roc_auc_score

    out: dict[str, Any] = {
        "rows": len(y),
        "transfer_rate": float(y.mean()) if len(y) else None,
        "auc": None,
        "predictor_balanced_accuracy": None,
        "rule_balanced_accuracy": None,
        "calibration": calibration(p, y) if len(y) else [],
    }
    if len(y) < MIN_ROWS:
        return out | {"reason": f"{len(y)} held-out outcomes, fewer than {MIN_ROWS}"}
    if len(set(y.tolist())) < 2:
        return out | {"reason": "the held-out outcomes are all of one class"}
    return out | {
        "auc": float(roc_auc_score(y, p)),
        "predictor_balanced_accuracy": float(balanced_accuracy_score(y, p >= cut)),
        "rule_balanced_accuracy": float(balanced_accuracy_score(y, rule)),
    }


def reality_blind_ceiling(samples: Sequence[Sample]) -> float | None:
    """The highest AUC any predictor that sees only the candidate and speed (as every
    gate-side feature does) can reach on these rows: each (run, candidate, speed)'s own
    observed transfer rate as its prediction. Where realities disagree on a candidate,
    no such predictor can tell them apart; None with one class only."""
    from sklearn.metrics import roc_auc_score

    y = [s.transferred for s in samples]
    if len(set(y)) < 2:
        return None
    groups: dict[tuple[str, str, float], list[bool]] = {}
    for s in samples:
        groups.setdefault((s.store, s.candidate, s.speed), []).append(s.transferred)
    rate = [float(np.mean(groups[(s.store, s.candidate, s.speed)])) for s in samples]
    return float(roc_auc_score(y, rate))


def split(train: Sequence[Sample], test: Sequence[Sample]) -> dict[str, Any]:
    """Fit on ``train``, judge on ``test``."""
    if not train or not test:
        return metrics(np.array([]), np.array([]), np.array([]))
    x, y = matrix(test)
    rule = np.array([s.validated for s in test], dtype=int)
    model = fit(train)
    out = metrics(model.probability(x), y, rule, model.threshold)
    return out | {"auc_ceiling": reality_blind_ceiling(test)}


def cross_validate(
    samples: Sequence[Sample], group: Callable[[Sample], str], unseen_candidates: bool = False
) -> dict[str, Any]:
    """Hold out each group in turn (a reality, a run), train on the others, and judge the
    pooled held-out predictions. ``unseen_candidates``: leave out held-out rows of a motion
    the training rows hold (runs of one seed share candidates)."""
    groups = sorted({group(s) for s in samples})
    if len(groups) < 2:
        out = metrics(np.array([]), np.array([]), np.array([]))
        return out | {"groups": groups, "reason": f"{len(groups)} group: nothing to hold out"}
    p: list[float] = []
    cut: list[float] = []
    held: list[Sample] = []
    dropped = 0
    for g in groups:
        train = [s for s in samples if group(s) != g]
        seen = {s.motion_hash for s in train} if unseen_candidates else set()
        test = [s for s in samples if group(s) == g and s.motion_hash not in seen]
        dropped += sum(1 for s in samples if group(s) == g) - len(test)
        if train and test:
            model = fit(train)
            p += model.probability(matrix(test)[0]).tolist()
            cut += [model.threshold] * len(test)
            held += test
    out = pooled(p, cut, held) | {"groups": groups}
    return out | ({"left_out_seen_candidates": dropped} if unseen_candidates else {})


def pooled(p: Sequence[float], cut: Sequence[float], held: Sequence[Sample]) -> dict[str, Any]:
    """The figures of held-out predictions ``p`` (each with its model's ``cut``) pooled
    over the groups held out in turn, with the reality-blind ceiling on those rows."""
    y = matrix(held)[1] if held else np.array([])
    rule = np.array([s.validated for s in held], dtype=int)
    out = metrics(np.array(p), y, rule, np.array(cut))
    return out | {"auc_ceiling": reality_blind_ceiling(held)}


def by_reality(samples: Sequence[Sample]) -> dict[str, Any]:
    return cross_validate(samples, lambda s: s.reality)


def by_run(samples: Sequence[Sample]) -> dict[str, Any]:
    return cross_validate(samples, lambda s: s.store, unseen_candidates=True)


def figures_text(m: dict[str, Any]) -> str:
    """One line of a cross-validation's figures."""
    if m["auc"] is None:
        return f"no figures: {m.get('reason', 'too few outcomes')}"
    return (
        f"AUC {m['auc']:.2f} over {m['rows']} held-out outcomes "
        f"({m['transfer_rate']:.0%} transferred); balanced accuracy "
        f"{m['predictor_balanced_accuracy']:.2f} at p >= the training transfer rate, "
        f"the fixed rule's {m['rule_balanced_accuracy']:.2f} on the same rows"
        + (
            f" (a predictor blind to the reality reaches at most AUC {m['auc_ceiling']:.2f})"
            if m.get("auc_ceiling") is not None
            else ""
        )
    )


def calibration_text(m: dict[str, Any]) -> list[str]:
    return [
        f"  p {b['low']:.1f}-{b['high']:.1f}: {b['count']:>5} outcomes, "
        f"predicted {b['mean_predicted']:.2f}, observed {b['observed_rate']:.2f}"
        for b in m["calibration"]
        if b["count"]
    ]
