"""The next play on this robot, and when to stop: among the kicks that never fell here
and whose P(fall) upper bound is under the limit, the highest upper confidence bound of
travel (a kick played before may be played again: its bound has shrunk, so it is chosen
again only while it still promises most); stop when the best measured is close to the
best predicted, at the budget, or when no kick is under the fall limit (Cully et al.,
*Nature* 2015)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from models.adaptation.falls import fall_belief, under, upper
from models.adaptation.pool import Kick, Play, best_measured, checked, fallen, normalised
from models.adaptation.travel import posterior
from models.checks import integer

#: The optimism of the upper confidence bound, in posterior standard deviations: with the
#: signal at half the pool's kick, an unplayed kick far from every play is worth trying
#: over a played one while its prediction is within about half a kick of what that one
#: measured; more would spend the budget on corners, less would stop at the first kick
#: that is not bad.
KAPPA = 1.0
#: The highest upper bound of P(fall) a kick may have to be suggested. Above the prior's
#: (0.14): every validated kick is playable before any play; below what one fall makes of
#: its kick (0.28) and of a kick correlated 0.4 or more with it (one length scale apart,
#: about, with no safe play there): a fall takes its neighbourhood with it.
FALL_LIMIT = 0.2
#: Stop when the best measured is at least this share of the best predicted: Cully et
#: al.'s criterion, as they stated it.
CLOSE_ENOUGH = 0.9
#: Plays at most, by default: what an operator gives one robot at one speed (Koos et
#: al., IEEE TEC 2013, cross the gap with about ten).
BUDGET = 10
#: The posterior interval of a kick's travel: 95 %, as the lab's Wilson intervals.
Z95 = 1.96


@dataclass(frozen=True)
class Prediction:
    """What the model holds of one kick on this robot."""

    candidate: str
    #: Posterior mean travel (m) and its standard deviation.
    travel_m: float
    std_m: float
    #: The Beta belief of its P(fall).
    fall_a: float
    fall_b: float
    #: Whether it may be suggested: it never fell here and is under the fall limit.
    allowed: bool

    @property
    def interval_m(self) -> tuple[float, float]:
        """The 95 % interval of its mean travel (m)."""
        return self.travel_m - Z95 * self.std_m, self.travel_m + Z95 * self.std_m

    @property
    def p_fall_upper(self) -> float:
        """The upper 90 % quantile of P(fall)."""
        return upper(self.fall_a, self.fall_b)

    @property
    def ucb_m(self) -> float:
        return self.travel_m + KAPPA * self.std_m


@dataclass(frozen=True)
class Suggestion:
    """Go (play ``pick``) or stop (keep ``pick``: the best measured; None if none)."""

    pick: Prediction | None
    plays: int
    stop: bool
    why: str
    best_measured_m: float | None
    best_predicted_m: float | None


def predictions(kicks: Sequence[Kick], plays: Sequence[Play]) -> list[Prediction]:
    """Every kick of the pool as the model sees it after ``plays``, in the pool's order."""
    index = checked(kicks, plays)
    pool = np.array([normalised(k.descriptor) for k in kicks])
    priors = np.array([k.prior_m for k in kicks], dtype=float)
    rows = np.array([index[p.candidate] for p in plays], dtype=int)
    mean, std = posterior(pool, priors, rows, np.array([p.counted_m for p in plays]))
    belief = fall_belief(pool, rows, np.array([p.fell for p in plays], dtype=bool))
    down = fallen(plays)
    return [
        Prediction(
            k.candidate,
            float(mean[i]),
            float(std[i]),
            float(belief[i, 0]),
            float(belief[i, 1]),
            k.candidate not in down and under(FALL_LIMIT, *belief[i]),
        )
        for i, k in enumerate(kicks)
    ]


def stop_reason(
    best_measured_m: float | None, best_predicted_m: float | None, plays: int, budget: int
) -> str | None:
    """Why to stop, or None: the one stop rule, of the model and of any other order of
    play set beside it."""
    if (
        best_measured_m is not None
        and best_predicted_m is not None
        and best_measured_m >= CLOSE_ENOUGH * best_predicted_m
    ):
        return (
            f"the best measured, {best_measured_m:.2f} m, is at least {CLOSE_ENOUGH:.0%} of "
            f"the best predicted, {best_predicted_m:.2f} m"
        )
    if plays >= budget:
        return f"{plays} plays: the budget"
    return None


def suggest(kicks: Sequence[Kick], plays: Sequence[Play], budget: int = BUDGET) -> Suggestion:
    """The next play, or stop and why."""
    integer("adaptation budget", budget, 1, 1000)
    held = predictions(kicks, plays)
    by_id = {p.candidate: p for p in held}
    allowed = [p for p in held if p.allowed]
    best = best_measured(plays)
    best_m = None if best is None else best[1]
    best_predicted = max((p.travel_m for p in allowed), default=None)
    why = stop_reason(best_m, best_predicted, len(plays), budget)
    if why is None and not allowed:
        why = f"no kick that has not fallen here is under the fall limit ({FALL_LIMIT:.0%})"
    if why is not None:
        kept = None if best is None else by_id[best[0]]
        return Suggestion(kept, len(plays), True, why, best_m, best_predicted)
    pick = max(allowed, key=lambda p: p.ucb_m)
    return Suggestion(
        pick, len(plays), False, "the highest upper confidence bound", best_m, best_predicted
    )
