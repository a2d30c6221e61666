"""The operator console (Textual): the views, and what comes in from the link.

The app holds only pictures of what the evolver and the bridges say (:mod:`tui.model`);
all Zenoh work happens in the link's thread workers (:mod:`tui.link`), which post
messages here. The e-stop (space) is a priority binding, so it works from every view
and dialog; it goes out at once from a thread that waits for nothing else. The keys'
actions are in :mod:`tui.operator`, what their replies do in :mod:`tui.replies`.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
from typing import ClassVar

import zenoh
from textual import work
from textual.app import App, ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.widgets import Footer, Static, TabbedContent, TabPane

from models.errors import InputError
from models.gate.tickets import Ticket
from models.motion.keyframes import Motion
from runtime.sockets import listening
from runtime.zenoh_cli import ZenohOptions
from tui import status
from tui.demo import DemoStack
from tui.link import Link
from tui.messages import (
    CandidateChanged,
    CandidatesListed,
    HoldNote,
    LinkNote,
    NoEvolver,
    OutcomeSeen,
    ProgressMade,
    RobotPresence,
    RobotStateSeen,
    StatusReply,
    WorkerPresence,
)
from tui.model import Candidates, RobotPicture, Robots, RunPicture
from tui.operator import OperatorActions
from tui.options import ConsoleOptions
from tui.presence import PRESENCE_KEY, needs_presence
from tui.replies import ReplyHandlers
from tui.views import Views, put
from tui.views.gate import GateView
from tui.views.log import EventLog
from tui.views.robot import Controls, Deadman, RobotView
from tui.views.run import RunView

VIEWS = ("run", "gate", "robot", "log")
#: Threads for the link's loops and requests (the asyncio default is cores + 4).
THREADS = 16


class ConsoleBase(App[None]):
    """The console without the operator's keys (:class:`DualsimApp` adds them)."""

    CSS_PATH = "app.tcss"
    TITLE = "dualsim"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "estop", "E-STOP", priority=True),
        # Hold-to-run: taken from every view and dialog, as its repeats must be.
        Binding(PRESENCE_KEY, "present", "Hold to run", show=False, priority=True),
        Binding("1", "view('run')", "Run", show=False),
        Binding("2", "view('gate')", "Gate", show=False),
        Binding("3", "view('robot')", "Robot", show=False),
        Binding("4", "view('log')", "Log", show=False),
        Binding("a", "approve", "Approve"),
        Binding("x", "reject", "Reject"),
        Binding("v", "revalidate", "Revalidate"),
        Binding("e", "execute", "Execute"),
        Binding("t", "target", "Target"),
        Binding("u", "stand_up", "Stand up"),
        Binding("w", "posture('wake')", "Wake", show=False),
        Binding("r", "posture('rest')", "Rest", show=False),
        Binding("ctrl+r", "reset_estop", "Reset e-stop", show=False),
        Binding("minus", "speed(-1)", "Slower"),
        Binding("plus,equals_sign", "speed(1)", "Faster"),
        Binding("q", "quit", "Quit"),
    ]

    def __init__(self, options: ConsoleOptions, demo: DemoStack | None = None) -> None:
        super().__init__()
        self.options, self.demo, self.clock = options, demo, options.clock
        self.run_picture = RunPicture(run=options.run)
        self.candidates = Candidates()
        self.robots = Robots()
        self.engines: dict[str, str] = {}
        self.target, self.speed, self.note = options.robot, options.speed, ""
        self.tickets: dict[str, tuple[Ticket, Motion]] = {}
        #: Executions this console started, in order (their heartbeat is ours to send).
        self.ours: list[str] = []
        self.link: Link | None = None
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
            self.connect(self.options.zenoh)
        else:
            self.log_line("no Zenoh session (test mode)", "warning")
        if self.options.live:
            self.set_interval(0.1, self._pet)
            self.set_interval(1.0, self.refresh_views)
        self.refresh_views()

    @work(thread=True, exit_on_error=False)
    def connect(self, options: ZenohOptions) -> None:
        """Open the session off the UI thread (it can take a while), then start the loops."""
        try:
            link = Link(
                options.apply(zenoh.Config),
                self.post_message,
                self.options.run,
                self.options.operator,
                self.options.hold_window_s,
            )
            link.open()
        except (zenoh.ZError, InputError) as exc:
            self.post_message(LinkNote(f"cannot open the Zenoh session: {exc}", "error"))
            return
        level, line = listening("the console")
        self.post_message(LinkNote(line, "warning" if level >= logging.WARNING else "info"))
        self.call_from_thread(self._start_loops, link)

    def _start_loops(self, link: Link) -> None:
        self.link = link
        for loop in (link.stopper, link.pump, link.beat, link.poll):
            self.run_worker(loop, thread=True, name=loop.__name__, exit_on_error=False)
        self.log_line("Zenoh session open", "good")

    async def on_unmount(self) -> None:
        if self.link is not None:
            await asyncio.to_thread(self.link.close)

    def _pet(self) -> None:
        if self.link is not None:
            self.link.heart.pet()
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
        if self.link is not None and not m.alive:
            self.refresh_status()

    def on_robot_presence(self, m: RobotPresence) -> None:
        self.robots.on_presence(m.robot, m.present)
        self.target = self.target or m.robot
        self.log_line(
            f"bridge for robot {m.robot} {'is up' if m.present else 'is gone'}",
            "good" if m.present else "error",
        )
        if not m.present and self.link is not None and self.link.heart.holding == m.robot:
            self.link.heart.release()  # nobody left to hear it
            self.note = f"The bridge for {m.robot} went away during the execution"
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
            if o.execution in self.ours:
                self.note = f"Execution {o.execution}: {o.state}{why}"
                if self.link is not None and not self.running_ours():
                    self.link.heart.release()
        self.refresh_views("controls")

    def on_link_note(self, m: LinkNote) -> None:
        self.log_line(m.text, m.severity)
        if m.severity == "error":
            self.notify(m.text, severity="error")

    def on_hold_note(self, m: HoldNote) -> None:
        self.note = m.text
        self.log_line(m.text, m.severity)
        if m.severity == "error":
            self.notify(m.text, severity="error")
        self.refresh_views("controls")

    def on_gate_view_highlighted(self, m: GateView.Highlighted) -> None:
        offered = self._offered(m.candidate)
        if offered and self.speed not in offered:  # the slowest validated one: the safe start
            self.speed = offered[0]
        self.refresh_views("gate", "robot")

    def on_tabbed_content_tab_activated(self, m: TabbedContent.TabActivated) -> None:
        if m.pane.id == "gate" and self.tabs.active == "gate":  # not a late message
            self.gate_view.focus_table()
        self.refresh_views()

    # --- rendering ----------------------------------------------------------------------

    def refresh_views(self, *which: str) -> None:
        """Re-render the top bar and the named views (all if none) that are on screen;
        ``controls`` is the Robot view without its figure, for a quick key."""
        now = self.clock()
        active = self.tabs.active
        heartbeat = self._beating()
        put(self.topbar, status.topbar(self.run_picture, self._robot(), heartbeat, now))
        shown = which or VIEWS
        if "run" in shown and active == "run":
            self.run_view.show(self.run_picture, self.engines, now)
        if "gate" in shown:
            self.gate_view.show(self.candidates, self._ticket_notes(now))
        if ("robot" in shown or "controls" in shown) and active == "robot":
            robot = self._robot()
            running = self.robots.running(robot.name) if robot is not None else None
            pose = "robot" in shown
            self.robot_view.show(robot, running, self._controls(), now, pose)

    def running_ours(self) -> list[str]:
        """This console's executions that have not ended (as far as outcomes tell)."""
        outcomes = self.robots.outcomes
        return [e for e in self.ours if e not in outcomes or not outcomes[e].final]

    def _robot(self) -> RobotPicture | None:
        return self.robots.robots.get(self.target) if self.target else None

    def _top_speed(self) -> float:
        """The highest speed on offer: the gate's maximum, and the target bridge's."""
        robot = self._robot()
        bridge = robot.state.max_speed if robot is not None and robot.state is not None else 1.0
        return min(self.run_picture.max_speed, bridge)

    def _offered(self, cid: str) -> tuple[float, ...]:
        """The speeds the candidate may be run at here: validated, open on this robot's
        speed ramp, and within the maxima."""
        view = self.candidates.views.get(cid)
        if view is None:
            return ()
        top = self._top_speed()
        ramp = view.ramp_position(self.run_picture.ramp, self.target)
        return tuple(
            s for s in view.validated_speeds() if s <= top and (ramp is None or ramp.allows(s))
        )

    def _ramp_text(self, cid: str) -> str:
        view = self.candidates.views.get(cid)
        ramp = view.ramp_position(self.run_picture.ramp, self.target) if view else None
        if ramp is None or not ramp.steps or not self.target:
            return ""  # no ramp, or nothing validated on it: "none offered" says enough
        return f"ramp on {self.target}: {ramp.text()}"

    def _controls(self) -> Controls:
        cid = self.gate_view.selected
        return Controls(
            target=self.target,
            speed=self.speed,
            max_speed=self._top_speed(),
            candidate=self.candidates.views.get(cid),
            offered=self._offered(cid),
            ramp=self._ramp_text(cid),
            heartbeat=self._beating(),
            note=self.note,
            deadman=self._deadman(),
        )

    def _beating(self) -> bool:
        """The console sends the operator heartbeat (held, and not waiting for a person)."""
        heart = self.link.heart if self.link is not None else None
        return heart is not None and bool(heart.holding) and not heart.waiting

    def _deadman(self) -> Deadman | None:
        """What keeps the target robot's dead-man held (None: no robot kind known)."""
        robot = self._robot()
        kind = robot.state.target if robot is not None and robot.state is not None else ""
        if not kind:
            return None
        heart = self.link.heart if self.link is not None else None
        return Deadman(
            needs_presence(kind, self.options.hold_on_mock),
            heart is not None and heart.presence.present(),
            heart is not None and heart.waiting,
        )

    def _ticket_notes(self, now: float) -> dict[str, str]:
        for cid, (ticket, _) in list(self.tickets.items()):
            if ticket.expires <= now:
                del self.tickets[cid]
        return {
            cid: f"{t.target} at speed {t.speed:g}, expires in {t.expires - now:.0f} s"
            for cid, (t, _) in self.tickets.items()
        }

    def log_line(self, text: str, severity: str = "info") -> None:
        self.event_log.add(text, severity, self.clock())

    @work(thread=True, group="status", exclusive=True, exit_on_error=False)
    def refresh_status(self) -> None:
        if self.link is not None:
            for s in self.link.status():
                self.post_message(StatusReply(s))


class DualsimApp(OperatorActions, ReplyHandlers, ConsoleBase):
    """The operator console: :class:`ConsoleBase` with the keys' actions and what their
    requests' replies do."""
