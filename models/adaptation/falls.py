"""Whether a kick falls on this robot: a Beta belief per kick, the prior saying that a
validated kick seldom falls, each play counted toward every kick by the travel model's
correlation between them (a fall near a kick is nearly a fall of it, a fall far away
says little), judged by its upper 90 % quantile, so a kick is suggested only while it is
plausibly safe, not merely on average."""

from __future__ import annotations

import math

import numpy as np

from models.adaptation.kernel import correlation

#: Beta(a0, b0) before any play: mean 5 %, the weight of ten plays. Validated candidates
#: fell in 14 of 480 fleet plays on the best run (3 %, docs/design.md); 5 % rounds that up
#: to be cautious, and ten plays (the default budget) make a search's own plays weigh as
#: much as the prior by its end.
FALL_PRIOR = (0.5, 9.5)
#: The quantile of the belief a kick's P(fall) is judged by.
QUANTILE = 0.9


def fall_belief(pool: np.ndarray, rows: np.ndarray, fell: np.ndarray) -> np.ndarray:
    """Each kick's Beta(a, b) after the plays (n x 2; ``pool``: normalised descriptors;
    ``rows``: the kick of each play; ``fell``: whether it fell)."""
    weights = correlation(pool, pool[rows]) if len(rows) else np.zeros((len(pool), 0))
    falls = weights @ fell.astype(float)
    stood = weights @ (1.0 - fell.astype(float))
    return np.column_stack([FALL_PRIOR[0] + falls, FALL_PRIOR[1] + stood])


def upper(a: float, b: float) -> float:
    """The upper :data:`QUANTILE` of P(fall) under Beta(a, b)."""
    return beta_quantile(QUANTILE, a, b)


def under(limit: float, a: float, b: float) -> bool:
    """Whether that upper quantile is below ``limit`` (the distribution function at the
    limit: one evaluation, where the quantile takes sixty)."""
    return beta_cdf(limit, a, b) > QUANTILE


def beta_quantile(q: float, a: float, b: float) -> float:
    """The ``q`` quantile of Beta(a, b), by bisection of its distribution function (60
    halvings: to the last bit a float keeps in [0, 1])."""
    low, high = 0.0, 1.0
    for _ in range(60):
        mid = (low + high) / 2
        low, high = (mid, high) if beta_cdf(mid, a, b) < q else (low, mid)
    return (low + high) / 2


def beta_cdf(x: float, a: float, b: float) -> float:
    """The regularised incomplete beta function I_x(a, b): its continued fraction on the
    side of x where it converges fast, the symmetry I_x(a, b) = 1 - I_(1-x)(b, a) on the
    other."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):  # flipped once: rounding may put 1 - x past b's side too
        return 1.0 - _by_fraction(1.0 - x, b, a)
    return _by_fraction(x, a, b)


def _by_fraction(x: float, a: float, b: float) -> float:
    log_front = (
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    )
    return math.exp(log_front) * _fraction(x, a, b) / a


def _fraction(x: float, a: float, b: float) -> float:
    """1 / (1 + d1 / (1 + d2 / (1 + ...))) of the incomplete beta, by Lentz's method:
    d(2m+1) = -(a+m)(a+b+m)x / ((a+2m)(a+2m+1)), d(2m) = m(b-m)x / ((a+2m-1)(a+2m))."""
    tiny = 1e-300
    f, c, d = tiny, tiny, 0.0
    for i in range(1000):
        m = i // 2
        if i == 0:
            term = 1.0
        elif i % 2:
            term = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
        else:
            term = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
        d = 1.0 + term * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + term / c
        c = c if abs(c) > tiny else tiny
        f *= c * d
        if abs(c * d - 1.0) < 1e-14:
            break
    return f
