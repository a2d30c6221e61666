"""The console's shell: its views, the pictures they show (:mod:`tui.model`), and what
comes in from the link, the operator's replies included.

The app holds pictures of what the evolver and the bridges say and the operator's choice
of robot and speed. It is given the :class:`tui.operator.Operator`, which owns the link,
the tickets and the heartbeat; the operator's threads speak to it only through messages
(:mod:`tui.messages`). The keys and what they ask for are :mod:`tui.app`'s.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
from functools import partial

from textual import work
from textual.app import App, ComposeResult
from textual.containers import Horizontal
from textual.widgets import Footer, Static, TabbedContent, TabPane

from models.vocab import CandidateState, ExecutionState
from models.wire.robot_protocol import Outcome
from tui import offer, status
from tui.auto import Auto
from tui.demo import DemoStack
from tui.dialogs import BallTravel
from tui.messages import (
    CandidateChanged,
    CandidatesListed,
    EstopAnswered,
    ExecutionAnswered,
    GateAnswered,
    HoldNote,
    LinkNote,
    MeasureAnswered,
    NoEvolver,
    OutcomeSeen,
    PostureAnswered,
    ProgressMade,
    ResetAnswered,
    RobotPresence,
    RobotStateSeen,
    StatusReply,
    SuggestAnswered,
    WorkerPresence,
)
from tui.model import Candidates, RobotPicture, Robots, RunPicture
from tui.operator import Loop, Operator
from tui.options import ConsoleOptions
from tui.replies import Report
from tui.views import Views, put
from tui.views.gate import GateView
from tui.views.log import EventLog
from tui.views.robot import Controls, RobotView
from tui.views.run import RunView

VIEWS = ("run", "gate", "robot", "log")


def unmeasured(o: Outcome) -> bool:
    """A play that stood on a robot that measured no ball: its operator may say how far."""
    return o.final and o.state == ExecutionState.TRANSFERRED and o.summary.ball_m is None


#: A candidate's states once an execution of it has ended (and is stored).
PLAYED = (CandidateState.TRANSFERRED, CandidateState.FELL, CandidateState.ABORTED)
#: Threads for the link's loops and requests (the asyncio default is cores + 4).
THREADS = 16


class ConsoleShell(App[None]):
    """The console's views and what comes in to them; :class:`tui.app.DualsimApp` adds
    the keys and what they ask for."""

    CSS_PATH = "app.tcss"
    TITLE = "dualsim"
    ENABLE_COMMAND_PALETTE = False

    def __init__(
        self, options: ConsoleOptions, operator: Operator, demo: DemoStack | None = None
    ) -> None:
        super().__init__()
        self.options, self.operator, self.demo, self.clock = options, operator, demo, options.clock
        operator.attach(self.post_message)
        self.run_picture = RunPicture(run=options.run)
        self.candidates = Candidates()
        self.robots = Robots()
        self.engines: dict[str, str] = {}
        self.target, self.speed = options.robot, options.speed
        #: Each robot's last answer to a suggest (its adaptation), asked by the operator.
        self.suggestions: dict[str, SuggestAnswered] = {}
        #: Auto mode, while on (:mod:`tui.auto`; its keys and steps are the app's).
        self.auto: Auto | None = None
        if not options.live:
            self.animation_level = "none"

    # --- layout and start ------------------------------------------------------------

    def compose(self) -> ComposeResult:
        # Kept as attributes: a dialog on top hides them from queries, not from updates.
        note = self.demo.settings.note(self.demo.folder) if self.demo is not None else ""
        self.topbar = Static("", id="topbar")
        self.tabs = Views(initial="run", id="views")
        self.run_view = RunView(note, id="run-view")
        self.gate_view = GateView(id="gate-view")
        self.robot_view = RobotView(id="robot-view")
        self.event_log = EventLog(id="log-view", wrap=True, markup=False)
        with Horizontal(id="top"):
            yield self.topbar
            yield Static(" SPACE = E-STOP ", id="estop")
        with self.tabs:
            with TabPane("1 Run", id="run"):
                yield self.run_view
            with TabPane("2 Gate", id="gate"):
                yield self.gate_view
            with TabPane("3 Robot", id="robot"):
                yield self.robot_view
            with TabPane("4 Log", id="log"):
                yield self.event_log
        yield Footer()

    def on_mount(self) -> None:
        pool = concurrent.futures.ThreadPoolExecutor(THREADS, thread_name_prefix="console")
        asyncio.get_running_loop().set_default_executor(pool)
        self.log_line(f"console started for operator {self.options.operator}")
        if self.options.zenoh is not None:
            self.run_worker(self._connect, thread=True, exit_on_error=False)
        else:
            self.log_line("no Zenoh session (test mode)", "warning")
        if self.options.live:
            self.set_interval(0.1, self._pet)
            self.set_interval(1.0, self.refresh_views)
        self.refresh_views()

    def _connect(self) -> None:
        """Open the session off the UI thread (it can take a while), then start the loops."""
        loops = self.operator.connect()
        if loops:
            self.call_from_thread(self._start_loops, loops)

    def _start_loops(self, loops: tuple[Loop, ...]) -> None:
        for loop in loops:
            self.run_worker(loop, thread=True, name=loop.__name__, exit_on_error=False)
        self.log_line("Zenoh session open", "good")

    async def on_unmount(self) -> None:
        await asyncio.to_thread(self.operator.close)

    def _pet(self) -> None:
        self.operator.pet()
        if self.demo is not None:
            for line in self.demo.problems():
                self.log_line(line, "error")
                self.notify(line, severity="error", timeout=10)

    # --- what comes in ----------------------------------------------------------------

    def on_status_reply(self, m: StatusReply) -> None:
        was = self.run_picture.answered_at is None or self.run_picture.evolver_lost(self.clock())
        self.run_picture.on_status(m.status, self.clock())
        if was:
            self.log_line(f"evolver answers: run {m.status.run} is {m.status.state}", "good")
        self.refresh_views("run")

    def on_no_evolver(self, _: NoEvolver) -> None:
        known = self.run_picture.answered_at is not None
        lost_before = self.run_picture.evolver_lost(self.clock())
        self.run_picture.on_silence(self.clock())
        if known and not lost_before and self.run_picture.evolver_lost(self.clock()):
            self.log_line("the evolver stopped answering", "error")
        self.refresh_views("run")

    def on_progress_made(self, m: ProgressMade) -> None:
        self.run_picture.on_progress(m.progress)
        self.refresh_views("run")

    def on_candidate_changed(self, m: CandidateChanged) -> None:
        line = self.candidates.update(m.view)
        if line:
            self.log_line(line, status.severity(m.view.state))
        if m.view.state in PLAYED:  # a play is stored: the robots' next ones follow from it
            for robot in self.suggestions:
                self.ask_suggestion(robot)
        self.refresh_views("gate")

    def on_candidates_listed(self, m: CandidatesListed) -> None:
        for at, line, state in self.candidates.catch_up(list(m.views)):
            self.event_log.add(line, status.severity(state), at)
        self.log_line(f"gate lists {len(m.views)} candidates")
        self.refresh_views("gate")

    def on_worker_presence(self, m: WorkerPresence) -> None:
        if m.alive:
            self.engines[m.worker] = m.engine
        self.log_line(
            f"{m.engine} worker {m.worker} {'joined' if m.alive else 'left'}",
            "info" if m.alive else "warning",
        )
        if self.operator.link is not None and not m.alive:
            self.refresh_status()

    def on_robot_presence(self, m: RobotPresence) -> None:
        self.robots.on_presence(m.robot, m.present)
        self.target = self.target or m.robot
        self.log_line(
            f"bridge for robot {m.robot} {'is up' if m.present else 'is gone'}",
            "good" if m.present else "error",
        )
        if not m.present:
            self.operator.robot_gone(m.robot)
        self.refresh_views("robot")

    def on_robot_state_seen(self, m: RobotStateSeen) -> None:
        line = self.robots.on_state(m.state, self.clock())
        self.target = self.target or m.state.robot
        if line:
            self.log_line(line, "error" if m.state.fallen else "good")
        self.refresh_views("robot")

    def on_outcome_seen(self, m: OutcomeSeen) -> None:
        o = m.outcome
        if not self.robots.on_outcome(o):
            return
        if o.final:
            why = f": {o.reason}" if o.reason else ""
            self.log_line(
                f"execution {o.execution} of {o.candidate} on {o.robot}: {o.state}{why}",
                status.severity(o.state),
            )
            self.operator.outcome(o)
            if o.execution in self.operator.ours and unmeasured(o):
                self.ask_ball(o)
        self.refresh_views("controls")

    def ask_ball(self, o: Outcome) -> None:
        """Ask the operator how far the ball went, and tell the evolver (a thread)."""

        def answered(ball_m: float | None) -> None:
            if ball_m is None and self.auto is not None:
                self.auto_off("the ball travel was not entered")
            if ball_m is not None:
                job = partial(self.operator.measure, o.robot, o.execution, ball_m)
                self.run_worker(job, thread=True, group="adaptation", exit_on_error=False)

        self.push_screen(BallTravel(o.robot, o.execution, o.candidate), answered)

    def on_measure_answered(self, m: MeasureAnswered) -> None:
        if m.measurement is None:
            self.log_line(f"the evolver did not record the ball for {m.robot}: {m.reason}", "error")
            self.notify(m.reason, title="measurement refused", severity="error")
            return
        x = m.measurement
        self.log_line(f"{x.ball_m:.2f} m recorded for execution {x.execution} on {x.robot}", "good")
        if m.robot in self.suggestions:
            self.ask_suggestion(m.robot)

    def on_link_note(self, m: LinkNote) -> None:
        self.log_line(m.text, m.severity)
        if m.severity == "error":
            self.notify(m.text, severity="error")

    def on_hold_note(self, m: HoldNote) -> None:
        self.report(self.operator.hold_noted(m))

    def on_gate_answered(self, m: GateAnswered) -> None:
        self.report(self.operator.gate_answered(m))
        if m.ok and m.reply.candidate is not None:
            self.on_candidate_changed(CandidateChanged(m.reply.candidate))

    def on_execution_answered(self, m: ExecutionAnswered) -> None:
        if m.accepted is not None:
            self.tabs.active = "robot"
        self.report(self.operator.execution_answered(m))

    def on_suggest_answered(self, m: SuggestAnswered) -> None:
        was = self.suggestions.get(m.robot)
        self.suggestions[m.robot] = m
        said = m.reply.text() if m.reply is not None else f"{m.robot}: no suggestion: {m.reason}"
        before = was.reply.text() if was is not None and was.reply is not None else ""
        if said != before:
            self.log_line(said, "info" if m.reply is not None else "warning")
        self.refresh_views("controls")

    def ask_suggestion(self, robot: str) -> None:
        """Ask for ``robot``'s next play at the chosen speed (a thread worker)."""
        speed = self.speed if self.speed in self.run_picture.speeds else 0.0
        job = partial(self.operator.suggest, robot, speed)
        self.run_worker(job, thread=True, group="adaptation", exit_on_error=False)

    def on_posture_answered(self, m: PostureAnswered) -> None:
        self.report(self.operator.posture_answered(m))

    def on_reset_answered(self, m: ResetAnswered) -> None:
        self.report(self.operator.reset_answered(m))

    def on_estop_answered(self, m: EstopAnswered) -> None:
        self.report(self.operator.estop_answered(m))

    def report(self, r: Report | None) -> None:
        """Show what the operator object said: the log line, any alert, the controls."""
        if r is None:
            return
        self.log_line(r.line, r.severity)
        if r.alert:
            self.notify(r.alert, title=r.title, severity="error")
        self.refresh_views("controls")

    def on_gate_view_highlighted(self, m: GateView.Highlighted) -> None:
        offered = self._offered(m.candidate)
        if offered and self.speed not in offered:  # the slowest validated one: the safe start
            self.speed = offered[0]
        self.refresh_views("gate", "robot")

    def on_tabbed_content_tab_activated(self, _: TabbedContent.TabActivated) -> None:
        self.refresh_views()

    @work(thread=True, group="status", exclusive=True, exit_on_error=False)
    def refresh_status(self) -> None:
        for s in self.operator.status():
            self.post_message(StatusReply(s))

    # --- rendering ----------------------------------------------------------------------

    def refresh_views(self, *which: str) -> None:
        """Re-render the top bar and the named views (all if none) that are on screen;
        ``controls`` is the Robot view without its figure, for a quick key."""
        now = self.clock()
        active = self.tabs.active
        heartbeat = self.operator.beating
        put(self.topbar, status.topbar(self.run_picture, self._robot(), heartbeat, now))
        shown = which or VIEWS
        if "run" in shown and active == "run":
            self.run_view.show(self.run_picture, self.engines, now)
        if "gate" in shown:
            self.gate_view.show(self.candidates, self.operator.ticket_notes(now))
        if ("robot" in shown or "controls" in shown) and active == "robot":
            robot = self._robot()
            running = self.robots.running(robot.name) if robot is not None else None
            pose = "robot" in shown
            self.robot_view.show(robot, running, self._controls(), now, pose)

    def _robot(self) -> RobotPicture | None:
        return self.robots.robots.get(self.target) if self.target else None

    def _target_kind(self) -> str:
        robot = self._robot()
        return robot.state.target if robot is not None and robot.state is not None else ""

    def _top_speed(self) -> float:
        return offer.top_speed(self.run_picture, self._robot())

    def _offered(self, cid: str) -> tuple[float, ...]:
        view = self.candidates.views.get(cid)
        return offer.offered(view, self.run_picture, self.target, self._top_speed())

    def _controls(self) -> Controls:
        cid = self.gate_view.selected
        view = self.candidates.views.get(cid)
        return Controls(
            target=self.target,
            speed=self.speed,
            max_speed=self._top_speed(),
            candidate=view,
            offered=self._offered(cid),
            ramp=offer.ramp_text(view, self.run_picture, self.target),
            heartbeat=self.operator.beating,
            note=self.operator.note,
            deadman=self.operator.deadman(self._target_kind()),
            adaptation=self._adaptation(),
        )

    def _adaptation(self) -> str:
        asked = self.suggestions.get(self.target)
        if asked is None:
            return ""
        said = asked.reply.text() if asked.reply is not None else f"none: {asked.reason}"
        on = self.auto is not None and self.auto.robot == self.target
        return f"AUTO · {said}" if on else said

    def auto_off(self, why: str) -> None:
        """End auto mode and say why (in the log and an alert: the operator must know)."""
        if self.auto is None:
            return
        robot, self.auto = self.auto.robot, None
        self.log_line(f"auto mode on {robot} ended: {why}", "warning")
        self.notify(why, title=f"auto mode on {robot} ended", severity="warning")
        self.refresh_views("controls")

    def log_line(self, text: str, severity: str = "info") -> None:
        self.event_log.add(text, severity, self.clock())
