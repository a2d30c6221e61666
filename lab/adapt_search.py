"""One simulated search on one reality at one speed: the operator plays a strategy's
choices until the stop rule, each play drawn from the study's stored plays of that
kick there, and what it found is set against the oracle (the best kick of the pool
there, found by playing them all)."""

from __future__ import annotations

import random
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from models.adaptation.pool import Kick, Play, best_measured, fallen
from models.adaptation.suggest import CLOSE_ENOUGH, stop_reason, suggest
from models.ids import content_id
from models.vocab import Strategy

#: A search has found the robot's kick when its choice reaches this share of the oracle:
#: the study asks of the truth what the stop rule asks of the model.
ORACLE_SHARE = CLOSE_ENOUGH


@dataclass(frozen=True)
class Cell:
    """A reality at a speed: the pool, each kick's GA fitness and its stored plays."""

    reality: str
    speed: float
    kicks: tuple[Kick, ...]
    fitness: dict[str, float]
    stored: dict[str, tuple[Play, ...]]

    def true_m(self, candidate: str) -> float:
        """A kick's mean travel over its stored plays there (a fall counting 0)."""
        return statistics.fmean(p.counted_m for p in self.stored[candidate])

    @property
    def oracle_m(self) -> float:
        return max(self.true_m(k.candidate) for k in self.kicks)


def _seed(*parts: Any) -> int:
    return int(content_id(list(parts)), 16)


class Draws:
    """The plays a search gets: each kick's own seeded stream of its stored plays, so the
    n-th play of a kick is the same in every strategy's search of one repeat."""

    def __init__(self, cell: Cell, repeat: int) -> None:
        self.cell, self.repeat = cell, repeat
        self.streams: dict[str, random.Random] = {}

    def play(self, candidate: str) -> Play:
        key = (self.cell.reality, self.cell.speed, self.repeat, candidate)
        stream = self.streams.setdefault(candidate, random.Random(_seed(*key)))
        return stream.choice(self.cell.stored[candidate])


def _order(cell: Cell, strategy: Strategy, repeat: int) -> list[str]:
    """The fixed order of a strategy that learns nothing."""
    ids = sorted(k.candidate for k in cell.kicks)
    if strategy == Strategy.GATE_ORDER:
        return sorted(ids, key=lambda c: -cell.fitness[c])
    if strategy == Strategy.PRIOR:
        prior = {k.candidate: k.prior_m for k in cell.kicks}
        return sorted(ids, key=lambda c: -prior[c])
    random.Random(_seed(cell.reality, cell.speed, repeat, strategy)).shuffle(ids)
    return ids


def search(cell: Cell, strategy: Strategy, repeat: int, budget: int) -> list[Play]:
    """The plays of one search, to its stop: the model's (:func:`suggest`), or a fixed
    order's, each kick once, stopped by the same rule with the gate's predictions as the
    best it holds (of the kicks that have not fallen)."""
    draws = Draws(cell, repeat)
    plays: list[Play] = []
    if strategy == Strategy.SUGGEST:
        while not (next_play := suggest(cell.kicks, plays, budget)).stop:
            assert next_play.pick is not None  # a go always names its kick
            plays.append(draws.play(next_play.pick.candidate))
        return plays
    prior = {k.candidate: k.prior_m for k in cell.kicks}
    for candidate in _order(cell, strategy, repeat):
        best = best_measured(plays)
        down = fallen(plays)
        held = max((m for c, m in prior.items() if c not in down), default=None)
        if stop_reason(None if best is None else best[1], held, len(plays), budget):
            break
        plays.append(draws.play(candidate))
    return plays


def outcome(cell: Cell, plays: Sequence[Play]) -> dict[str, Any]:
    """What a search did: plays until its choice reached the share of the oracle (None:
    never), plays until it stopped, its falls, and its final choice over the oracle
    (None where no kick moves the ball forward there: nothing to find)."""
    oracle = cell.oracle_m
    reached = None
    if oracle > 0:
        for n in range(1, len(plays) + 1):
            choice = best_measured(plays[:n])
            if choice is not None and cell.true_m(choice[0]) >= ORACLE_SHARE * oracle:
                reached = n
                break
    final = best_measured(plays)
    return {
        "plays_to_90": reached,
        "plays_to_stop": len(plays),
        "falls": sum(p.fell for p in plays),
        "final_over_oracle": (
            None if oracle <= 0 else (0.0 if final is None else cell.true_m(final[0]) / oracle)
        ),
        "oracle_m": oracle,
    }
