"""A listing's selection (models.gate.selection): by state, by a validated speed, the
best by primary fitness, and the count per state."""

from __future__ import annotations

import pytest

from models.errors import InputError
from models.gate.selection import Selection, counts
from models.gate.speeds import SpeedVerdict
from models.vocab import CandidateState, Verdict
from models.wire.candidates import CandidateView


def view(cid: str, state: str, fitness: float, validated: tuple[float, ...] = ()) -> CandidateView:
    speeds = tuple(
        SpeedVerdict(s, Verdict.VALIDATED if s in validated else Verdict.MARGINAL, "", 0.0, 0.0)
        for s in (0.25, 0.5)
    )
    return CandidateView(cid, CandidateState(state), None, "", 1, fitness, "", "", speeds)


VIEWS = [
    view("a", "validated", 900.0, (0.25,)),
    view("b", "marginal", 1200.0),
    view("c", "validated", 1000.0, (0.25, 0.5)),
    view("d", "rejected", 1500.0, (0.5,)),
]


def test_the_selection_filters_then_takes_the_best():
    assert [v.id for v in Selection().apply(VIEWS)] == ["a", "b", "c", "d"]
    assert [v.id for v in Selection(("validated",)).apply(VIEWS)] == ["a", "c"]
    assert [v.id for v in Selection(validated_at=0.5).apply(VIEWS)] == ["c", "d"]
    assert [v.id for v in Selection(top=2).apply(VIEWS)] == ["d", "b"]
    assert [v.id for v in Selection(("validated",), 0.25, 1).apply(VIEWS)] == ["c"]
    assert [v.id for v in Selection(playable=True).apply(VIEWS)] == ["a", "c"]  # d: rejected


def test_counts_are_per_state_the_most_first_and_bad_bounds_are_refused():
    assert counts(VIEWS) == {"validated": 2, "marginal": 1, "rejected": 1}
    assert counts([]) == {}
    for bad in ({"top": 0}, {"validated_at": 2.0}):
        with pytest.raises(InputError):
            Selection(**bad)
