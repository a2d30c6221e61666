"""Short human forms of the numbers the views show."""

from __future__ import annotations

from rich.markup import escape

from models.vocab import ENGINE_NAMES, CandidateState
from models.wire.candidates import CandidateView

STATE_STYLES: dict[str, str] = {
    CandidateState.VALIDATED: "bold green",
    CandidateState.APPROVED: "bold cyan",
    CandidateState.EXECUTING: "bold yellow",
    CandidateState.TRANSFERRED: "green",
    CandidateState.MARGINAL: "yellow",
    CandidateState.UNSTABLE: "red",
    CandidateState.FELL: "bold red",
    CandidateState.ABORTED: "magenta",
    CandidateState.REJECTED: "dim",
    CandidateState.VALIDATING: "italic",
    CandidateState.EVOLVED: "",
}


def state(name: str) -> str:
    """A candidate or execution state as markup, in its colour."""
    style = STATE_STYLES.get(name, "")
    return f"[{style}]{escape(name)}[/]" if style else escape(name)


def duration(seconds: float) -> str:
    if seconds < 0:
        return "-"
    s = round(seconds)
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    return f"{s // 60}m{s % 60:02d}s"


def engine(name: str) -> str:
    return ENGINE_NAMES.get(name, name)


def trials(view: CandidateView) -> str:
    """``5, 0 fell`` for the trials a candidate has, or ``-``."""
    if not view.trials:
        return "-"
    return f"{len(view.trials)}, {view.falls} fell"


def speeds(view: CandidateView) -> str:
    """The speeds a candidate is validated at (``0.25 1``), or ``-``."""
    passed = view.validated_speeds()
    return " ".join(f"{s:g}" for s in passed) if passed else "-"


def outcome(view: CandidateView) -> str:
    """The latest execution's result on a robot, or ``-``."""
    if not view.executions:
        return "-"
    last = view.executions[-1]
    return f"{last.state} ({last.target} {last.speed:g})"
