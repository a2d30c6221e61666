"""The one kernel of both models: a Matern covariance (nu = 5/2) over normalised
descriptors, fixed before any study (docs/design.md, "Adaptation on the robot"); its
scale is the pool's own predicted travel, so the model reads the same in metres on a
robot that kicks 0.3 m and on one that kicks 3 m."""

from __future__ import annotations

import math

import numpy as np

from models.gate.rules import MIN_KICK_M

#: In normalised descriptor units (each axis's range is 1). One play informs the kicks
#: within about a third of an axis (3 grid cells of ball direction or lean, 1.5 of
#: margin; correlation 0.52 at one length scale) and says little past twice that (0.14),
#: so a failure on one side of the ball direction leaves the other side open. Cully et
#: al. took 0.4 over six axes; three axes are covered by fewer plays, so a little less.
LENGTH_SCALE = 0.3
#: The prior standard deviation of "robot minus engine", as a share of the pool's mean
#: predicted travel. The gate validates only kicks that keep at least half their travel
#: under its envelope (the kick share, 0.5), so within the envelope half the kick is one
#: standard deviation; a robot outside it (a floor that stops every kick) is two.
SIGNAL_SHARE = 0.5
#: The noise of one play, as a share of the same: the same kick on the same robot
#: differs by the robot's own mass draws and where the ball sits. A tenth, guessed before
#: any study: small beside the signal, so one play moves the posterior, and not nought,
#: so a replay averages rather than overwrites.
NOISE_SHARE = 0.1


def correlation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Matern 5/2 correlation (1 at distance 0) between the rows of ``a`` and ``b``."""
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1)) / LENGTH_SCALE
    root5 = math.sqrt(5.0) * d
    return np.asarray((1.0 + root5 + root5 * root5 / 3.0) * np.exp(-root5))


def travel_scale(priors: np.ndarray) -> float:
    """The pool's mean predicted travel (m), at least the least kick that counts, so a
    pool of kicks predicted to barely move the ball still has a scale."""
    return max(float(np.mean(priors)), MIN_KICK_M)
