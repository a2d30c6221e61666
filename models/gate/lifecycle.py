"""The candidate life cycle (DESIGN.md, "The gate"), one table of legal transitions.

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

OUTCOMES = ("transferred", "fell", "aborted")
STATES = (
    "evolved",
    "validating",
    "unstable",
    "marginal",
    "validated",
    "approved",
    "executing",
    *OUTCOMES,
    "rejected",
)
_SETTLED = {"unstable", "marginal", "validated", "approved", *OUTCOMES, "rejected"}

TRANSITIONS: dict[str, set[str]] = {
    "evolved": {"validating", "rejected"},
    "validating": {"unstable", "marginal", "validated", "rejected"},
    "unstable": {"validating", "rejected"},
    "marginal": {"validating", "rejected"},
    "validated": {"approved", "validating", "rejected"},
    "approved": {"approved", "executing", "validating", "rejected"},
    "executing": set(OUTCOMES),
    "transferred": {"approved", "validating", "rejected"},
    "fell": {"approved", "validating", "rejected"},
    "aborted": {"approved", "validating", "rejected"},
    "rejected": {"validating"},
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
    if to == "approved" and verdict != "validated":
        raise GateError(
            f"only a validated candidate can be approved (verdict: {verdict or 'none'})"
        )


def settled(state: str) -> bool:
    """Whether a state is at rest (no validation or execution under way)."""
    return state in _SETTLED
