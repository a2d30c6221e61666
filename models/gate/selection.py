"""Which candidates a listing shows, for a store of hundreds (a repertoire's elites judged
beside the generations' bests): by state, by a speed they are validated at, the best by
primary fitness; and how many are in each state. Pure, so ``dualsim-gate list`` and a
console may share it."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

from models.checks import integer, number
from models.gate.speeds import same_speed
from models.vocab import CandidateState
from models.wire.candidates import CandidateView


@dataclass(frozen=True)
class Selection:
    #: Only candidates in one of these states (empty: any).
    states: tuple[str, ...] = ()
    #: Only candidates validated at this speed (None: any).
    validated_at: float | None = None
    #: Only this many, the highest primary fitness first (None: all, in the store's order).
    top: int | None = None
    #: Only candidates an operator may run: validated at some speed, not rejected.
    playable: bool = False

    def __post_init__(self) -> None:
        if self.validated_at is not None:
            number("list --validated-at", self.validated_at, 0.01, 1.0)
        if self.top is not None:
            integer("list --top", self.top, 1, 1_000_000)

    def apply(self, views: Sequence[CandidateView]) -> list[CandidateView]:
        chosen = [
            v
            for v in views
            if (not self.states or v.state in self.states)
            and (
                self.validated_at is None
                or any(same_speed(s, self.validated_at) for s in v.validated_speeds())
            )
            and (not self.playable or (v.validated_speeds() and v.state != CandidateState.REJECTED))
        ]
        if self.top is not None:
            chosen = sorted(chosen, key=lambda v: (-v.fitness, v.id))[: self.top]
        return chosen


def counts(views: Sequence[CandidateView]) -> dict[str, int]:
    """How many candidates are in each state, the most first."""
    return dict(Counter(str(v.state) for v in views).most_common())
