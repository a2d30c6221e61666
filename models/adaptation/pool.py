"""What the model is given: the pool (each kick validated at the speed, its behaviour
descriptor and the gate's predicted travel there) and the plays so far on this robot;
checked once here, so the models after it take plain arrays."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from models.errors import InputError
from models.repertoire.descriptors import AXES


@dataclass(frozen=True)
class Kick:
    """A candidate of the pool."""

    candidate: str
    #: Ball direction (deg), peak lean (deg), least support margin (m): the repertoire's
    #: axes (:mod:`models.repertoire.descriptors`).
    descriptor: tuple[float, float, float]
    #: The gate's predicted ball travel at the speed (m): the model's prior mean.
    prior_m: float


@dataclass(frozen=True)
class Play:
    """One play on this robot: how far the ball went forward (m), and whether it fell."""

    candidate: str
    travel_m: float
    fell: bool

    @property
    def counted_m(self) -> float:
        """A fall counts as no travel: the kick is of no use on this robot."""
        return 0.0 if self.fell else self.travel_m


def normalised(descriptor: Sequence[float]) -> np.ndarray:
    """Each axis by its range to [0, 1] (clipped, as the grid puts an outside value in its
    edge cell), so one length scale fits all three."""
    low = np.array([a.low for a in AXES])
    span = np.array([a.high - a.low for a in AXES])
    return np.clip((np.asarray(descriptor, dtype=float) - low) / span, 0.0, 1.0)


def checked(kicks: Sequence[Kick], plays: Sequence[Play]) -> dict[str, int]:
    """Each candidate's index in the pool; InputError naming the first bad input."""
    if not kicks:
        raise InputError("adaptation: the pool is empty (no candidate validated at the speed)")
    index: dict[str, int] = {}
    for k in kicks:
        if k.candidate in index:
            raise InputError(f"adaptation: candidate {k.candidate!r} is in the pool twice")
        if len(k.descriptor) != len(AXES) or not all(math.isfinite(v) for v in k.descriptor):
            raise InputError(
                f"adaptation: candidate {k.candidate!r} has descriptor {k.descriptor!r}: "
                f"{len(AXES)} finite numbers wanted"
            )
        if not math.isfinite(k.prior_m):
            raise InputError(
                f"adaptation: candidate {k.candidate!r} has prior {k.prior_m!r} m: a finite "
                "number wanted"
            )
        index[k.candidate] = len(index)
    for n, p in enumerate(plays, 1):
        if p.candidate not in index:
            raise InputError(
                f"adaptation: play {n} is of candidate {p.candidate!r}, which is not in the pool"
            )
        if not math.isfinite(p.travel_m):
            raise InputError(
                f"adaptation: play {n} (of {p.candidate!r}) travelled {p.travel_m!r} m: a "
                "finite number wanted"
            )
    return index


def fallen(plays: Sequence[Play]) -> set[str]:
    """The candidates that fell on this robot: never suggested again."""
    return {p.candidate for p in plays if p.fell}


def best_measured(plays: Sequence[Play]) -> tuple[str, float] | None:
    """The robot's current choice: the played candidate with the best mean travel among
    those that never fell here (the first of equals, in the order first played)."""
    down = fallen(plays)
    travels: dict[str, list[float]] = {}
    for p in plays:
        if p.candidate not in down:
            travels.setdefault(p.candidate, []).append(p.travel_m)
    means = [(c, float(np.mean(t))) for c, t in travels.items()]
    return max(means, key=lambda cm: cm[1]) if means else None
