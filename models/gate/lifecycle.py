"""The candidate life cycle, one table of legal transitions (docs/reference/gate.md,
"Life cycle and tickets").

::

    evolved -> validating -> unstable | marginal | validated -> approved
            -> executing -> transferred | fell | aborted

An operator may reject a candidate at any time it is not executing, and
re-validate it whenever it is not being validated or executed. Approval needs
the latest verdict to be ``validated``: revalidation clears the verdict, so no
path reaches ``approved`` without passing validation again.
"""

from __future__ import annotations

from models.errors import InputError
from models.vocab import CandidateState as S

#: The states an execution ends a candidate in.
OUTCOMES = (S.TRANSFERRED, S.FELL, S.ABORTED)
STATES = tuple(S)
#: States in which a candidate is waiting for (or under) validation.
PENDING = frozenset({S.EVOLVED, S.VALIDATING})
_SETTLED = frozenset(S) - PENDING - {S.EXECUTING}

TRANSITIONS: dict[str, set[str]] = {
    S.EVOLVED: {S.VALIDATING, S.REJECTED},
    S.VALIDATING: {S.UNSTABLE, S.MARGINAL, S.VALIDATED, S.REJECTED},
    S.UNSTABLE: {S.VALIDATING, S.REJECTED},
    S.MARGINAL: {S.VALIDATING, S.REJECTED},
    S.VALIDATED: {S.APPROVED, S.VALIDATING, S.REJECTED},
    S.APPROVED: {S.APPROVED, S.EXECUTING, S.VALIDATING, S.REJECTED},
    S.EXECUTING: set(OUTCOMES),
    S.TRANSFERRED: {S.APPROVED, S.VALIDATING, S.REJECTED},
    S.FELL: {S.APPROVED, S.VALIDATING, S.REJECTED},
    S.ABORTED: {S.APPROVED, S.VALIDATING, S.REJECTED},
    S.REJECTED: {S.VALIDATING},
}


class GateError(InputError):
    """A transition the gate refuses; the message says why."""


def check(state: str, to: str, verdict: str | None) -> None:
    """Raise GateError unless ``state -> to`` is legal for a candidate with ``verdict``."""
    if state not in TRANSITIONS:
        raise GateError(f"unknown state {state!r}")
    if to not in TRANSITIONS[state]:
        allowed = ", ".join(sorted(TRANSITIONS[state])) or "nothing"
        raise GateError(f"a candidate in state {state!r} cannot become {to!r} (allowed: {allowed})")
    if to == S.APPROVED and verdict != S.VALIDATED:
        raise GateError(
            f"only a validated candidate can be approved (verdict: {verdict or 'none'})"
        )


def settled(state: str) -> bool:
    """Whether a state is at rest (no validation or execution under way)."""
    return state in _SETTLED
