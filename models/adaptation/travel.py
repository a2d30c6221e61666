"""How far each kick of the pool goes on this robot: a Gaussian process on the residual
(measured minus the gate's prediction) with the gate's prediction as prior mean, so
with no play it says what the gate says and each play moves its neighbours (the
textbook posterior, Rasmussen and Williams 2006, algorithm 2.1; the kernel fixed,
nothing fitted)."""

from __future__ import annotations

import numpy as np

from models.adaptation.kernel import NOISE_SHARE, SIGNAL_SHARE, correlation, travel_scale


def posterior(
    pool: np.ndarray, priors: np.ndarray, rows: np.ndarray, counted: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The posterior mean and standard deviation of each kick's mean travel (m).

    ``pool``: the kicks' normalised descriptors (n x 3); ``priors``: their predicted
    travel (m); ``rows``: the kick of each play so far (its row of ``pool``; a kick
    played twice is there twice); ``counted``: what each play travelled (a fall 0)."""
    scale = travel_scale(priors)
    signal, noise = (SIGNAL_SHARE * scale) ** 2, (NOISE_SHARE * scale) ** 2
    if len(rows) == 0:
        return priors.astype(float), np.full(len(pool), np.sqrt(signal))
    played = pool[rows]
    at_plays = correlation(played, played) * signal + noise * np.eye(len(rows))
    cross = correlation(played, pool) * signal
    chol = np.linalg.cholesky(at_plays)
    alpha = np.linalg.solve(chol.T, np.linalg.solve(chol, counted - priors[rows]))
    v = np.linalg.solve(chol, cross)
    variance = np.clip(signal - (v * v).sum(axis=0), 0.0, None)
    return priors + cross.T @ alpha, np.sqrt(variance)
