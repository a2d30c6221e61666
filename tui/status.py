"""The top bar: is there an evolver, a bridge, a standing robot, a heartbeat; and how
severe each state looks in the log."""

from __future__ import annotations

from models.vocab import CandidateState
from tui.model import RobotPicture, RunPicture

_SEVERITY: dict[str, str] = {
    CandidateState.VALIDATED: "good",
    CandidateState.TRANSFERRED: "good",
    CandidateState.APPROVED: "good",
    CandidateState.MARGINAL: "warning",
    CandidateState.ABORTED: "warning",
    CandidateState.REJECTED: "warning",
    CandidateState.UNSTABLE: "error",
    CandidateState.FELL: "error",
}


def severity(state: str) -> str:
    return _SEVERITY.get(state, "info")


def topbar(run: RunPicture, robot: RobotPicture | None, heartbeat: bool, now: float) -> str:
    return " │ ".join((_evolver(run, now), _robot(robot, now), _heart(heartbeat)))


def _evolver(run: RunPicture, now: float) -> str:
    if run.answered_at is None or run.evolver_lost(now):
        return "[b red]● no evolver[/]"
    p = run.latest
    gen = f" · gen {p.generation + 1}/{p.generations} · best {p.best:.0f}" if p else ""
    return f"[green]●[/] run {run.run} {run.state}{gen}"


def _robot(robot: RobotPicture | None, now: float) -> str:
    if robot is None:
        return "[b red]● no bridge[/]"
    if not robot.present:
        return f"[b red]● {robot.name}: bridge gone[/]"
    s = robot.state
    if s is None or robot.silent_for(now) is not None:
        return f"[yellow]●[/] {robot.name}: no state"
    if s.estop:
        return f"[b red]● {robot.name} ({s.target}) E-STOP LATCHED (ctrl+r: reset)[/]"
    if not s.connected:
        return f"[b red]● {robot.name}: NAOqi down[/]"
    if s.fallen:
        return f"[b red]● {robot.name} ({s.target}) FALLEN (u: stand up)[/]"
    doing = f" running {100 * s.progress:.0f}%" if s.busy else " standing"
    return f"[green]●[/] {robot.name} ({s.target}){doing}"


def _heart(heartbeat: bool) -> str:
    return "[b green]♥ heartbeat[/]" if heartbeat else "[dim]♡ no heartbeat[/]"
