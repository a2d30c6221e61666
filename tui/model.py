"""What the console currently knows, rebuilt from what the evolver and the bridges say.

Nothing here is the console's own: each field is the latest thing some process
published or answered (a status reply, a progress message, a candidate update, a
robot state, an outcome), so a console started late catches up by asking again.
Pure data and functions; the views render it, the app feeds it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from models.gate.rules import GateConfig
from models.wire.candidates import CandidateView
from models.wire.robot_protocol import Outcome, RobotState
from models.wire.telemetry import Progress, Status

#: A robot whose state is older than this is shown as silent.
STALE_S = 1.0
#: The evolver is shown as gone when its status went unanswered this long.
EVOLVER_LOST_S = 6.0


@dataclass
class RunPicture:
    """The run's status (for late joiners) with the progress published since."""

    run: str = ""
    state: str = ""
    config: dict[str, Any] = field(default_factory=dict)
    history: list[Progress] = field(default_factory=list)
    workers: list[dict[str, Any]] = field(default_factory=list)
    #: Clock time of the last status reply; None: no evolver has answered yet.
    answered_at: float | None = None
    #: Clock time of the last status request that nobody answered.
    unanswered_since: float | None = None

    def on_status(self, status: Status, now: float) -> None:
        self.run, self.state = status.run, status.state
        self.config = status.config
        self.workers = list(status.workers)
        newer = [p for p in self.history if p.generation > _last_generation(status.history)]
        self.history = [*status.history, *newer]
        self.answered_at, self.unanswered_since = now, None

    def on_silence(self, now: float) -> None:
        if self.unanswered_since is None:
            self.unanswered_since = now

    def on_progress(self, p: Progress) -> None:
        if self.run and p.run != self.run:
            return
        self.run = self.run or p.run
        if p.generation > _last_generation(self.history):
            self.history.append(p)

    @property
    def latest(self) -> Progress | None:
        return self.history[-1] if self.history else None

    def evolver_lost(self, now: float) -> bool:
        """No status answer ever (once we asked), or none for EVOLVER_LOST_S."""
        since = self.unanswered_since
        if since is None:
            return False
        return self.answered_at is None or now - since >= EVOLVER_LOST_S

    @property
    def max_speed(self) -> float:
        """The fastest speed the gate will sign a ticket for (1.0 until it says)."""
        return float(self.config.get("gate", {}).get("max_speed", 1.0))

    @property
    def speeds(self) -> tuple[float, ...]:
        """The speeds the gate validates, slowest first (its defaults until it says)."""
        given = self.config.get("gate", {}).get("speeds")
        return tuple(sorted(float(s) for s in given)) if given else GateConfig().speeds

    @property
    def ramp(self) -> tuple[float, ...]:
        """The gate's speed ramp per robot (its default until it says; empty: none)."""
        given = self.config.get("gate", {}).get("ramp")
        return tuple(sorted(float(s) for s in given)) if given is not None else GateConfig().ramp

    @property
    def engine(self) -> str:
        return str(self.config.get("engine", ""))


def _last_generation(history: tuple[Progress, ...] | list[Progress]) -> int:
    return history[-1].generation if history else -1


@dataclass
class Candidates:
    """The gate's candidates, each as its latest view."""

    views: dict[str, CandidateView] = field(default_factory=dict)

    def update(self, view: CandidateView) -> str | None:
        """Take a view; return a log line if its state changed from the one we knew."""
        old = self.views.get(view.id)
        self.views[view.id] = view
        if old is not None and old.state == view.state:
            return None
        before = f"{old.state} -> " if old else ""
        why = f": {view.reason}" if view.reason and view.state == view.verdict else ""
        return f"{view.id} {before}{view.state}{why}"

    def catch_up(self, views: list[CandidateView]) -> list[tuple[float, str, str]]:
        """Take a listing; return (time, log line, state) for every stored transition of
        the candidates not seen before, oldest first: a console started late gets the
        gate's past in its log."""
        past = []
        for view in views:
            if view.id not in self.views:
                for h in view.history:
                    step = f"{h.source} -> {h.to}" if h.source else str(h.to)
                    line = f"{view.id} {step}: {h.cause} ({h.actor})"
                    past.append((h.time, line, str(h.to)))
            self.views[view.id] = view
        return sorted(past)

    def ordered(self) -> list[CandidateView]:
        return sorted(self.views.values(), key=lambda v: (v.generation, v.id))


@dataclass
class RobotPicture:
    name: str
    present: bool = False
    state: RobotState | None = None
    seen_at: float | None = None

    def silent_for(self, now: float) -> float | None:
        """Seconds since the last state, if that is longer than STALE_S."""
        if self.seen_at is None:
            return None
        age = now - self.seen_at
        return age if age > STALE_S else None


@dataclass
class Robots:
    robots: dict[str, RobotPicture] = field(default_factory=dict)
    outcomes: dict[str, Outcome] = field(default_factory=dict)

    def robot(self, name: str) -> RobotPicture:
        return self.robots.setdefault(name, RobotPicture(name))

    def on_presence(self, name: str, present: bool) -> None:
        self.robot(name).present = present

    def on_state(self, state: RobotState, now: float) -> str | None:
        """Take a state; return a log line when the robot falls or gets up."""
        r = self.robot(state.robot)
        was_down = r.state is not None and r.state.fallen
        r.state, r.seen_at = state, now
        if state.fallen and not was_down:
            return f"robot {state.robot} is down (torso tilt {state.tilt:.0f} deg)"
        if was_down and not state.fallen:
            return f"robot {state.robot} is up again"
        return None

    def on_outcome(self, outcome: Outcome) -> bool:
        """Take an outcome; True if it is news (a new execution or a new state)."""
        old = self.outcomes.get(outcome.execution)
        self.outcomes[outcome.execution] = outcome
        return old is None or old.state != outcome.state

    def names(self) -> list[str]:
        return sorted(self.robots)

    def running(self, robot: str) -> Outcome | None:
        """The latest unfinished outcome on ``robot``."""
        for o in reversed(list(self.outcomes.values())):
            if o.robot == robot and not o.final:
                return o
        return None
