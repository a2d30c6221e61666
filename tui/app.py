"""The operator console (Textual): the global keys and what the views' keys ask for,
on :class:`tui.shell.ConsoleShell`.

Each view owns its keys and posts what they ask for (:class:`tui.views.acting.ActingView`,
:class:`tui.views.gate.GateView`); the app checks the request against what it shows, asks
before a real NAO moves, and hands it to the operator (:mod:`tui.operator`) in a thread
worker. The app's own keys are the global ones: the e-stop (space) and hold-to-run (h),
priority bindings, so they work from every view and dialog (the e-stop goes out at once
from a thread that waits for nothing else); the views' numbers; the key help; quit.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from functools import partial
from typing import ClassVar

from rich.markup import escape
from textual.binding import Binding, BindingType

from models.vocab import Target
from tui import offer
from tui.auto import Auto
from tui.dialogs import ConfirmNao, RejectReason
from tui.messages import ExecutionAnswered, HoldNote, OutcomeSeen, SuggestAnswered
from tui.operator import POSTURE_KEYS
from tui.presence import PRESENCE_KEY
from tui.shell import ConsoleShell
from tui.views.acting import ActingView
from tui.views.gate import GateView
from tui.views.robot import RobotView


class DualsimApp(ConsoleShell):
    """The operator console; see the module's docstring."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("space", "estop", "E-STOP", priority=True),
        # Hold-to-run: taken from every view and dialog, as its repeats must be.
        Binding(PRESENCE_KEY, "present", "Hold to run", show=False, priority=True),
        Binding("1", "view('run')", "Run", show=False),
        Binding("2", "view('gate')", "Gate", show=False),
        Binding("3", "view('robot')", "Robot", show=False),
        Binding("4", "view('log')", "Log", show=False),
        Binding("question_mark", "keys", "Keys"),
        Binding("q", "quit", "Quit"),
    ]

    # --- what the views ask for -----------------------------------------------------------

    def on_gate_view_verdict(self, m: GateView.Verdict) -> None:
        cid = self._chosen(m.candidate)
        if not cid:
            return
        if m.verb == "reject":

            def rejected(reason: str | None) -> None:
                if reason:
                    self._in_thread(partial(self.operator.reject, cid, reason), "gate")

            self.push_screen(RejectReason(cid), rejected)
        elif m.verb == "revalidate":
            self._in_thread(partial(self.operator.revalidate, cid), "gate")
        elif not (kind := self._target_kind()):
            self.notify("No robot to approve for: no bridge state seen", severity="warning")
        elif self._speed_offered(cid):
            approve = partial(self.operator.approve, cid, kind, self.speed, self.target)
            self._in_thread(approve, "gate")

    def on_acting_view_execute(self, _: ActingView.Execute) -> None:
        cid = self._chosen(self.gate_view.selected)
        if cid:
            self._execute(cid)

    def on_robot_view_suggest(self, _: RobotView.Suggest) -> None:
        if not self.target:
            self.notify("No robot to suggest for: no bridge state seen", severity="warning")
            return
        self.ask_suggestion(self.target)

    def on_robot_view_play(self, _: RobotView.Play) -> None:
        """Run the target robot's suggestion, at its speed, as an execute of it would."""
        asked = self.suggestions.get(self.target)
        reply = asked.reply if asked is not None else None
        if reply is None or reply.stop or not reply.candidate:
            why = "ask for one first (s)" if reply is None else reply.why
            self.operator.note = f"No suggestion to play for {self.target}: {why}"
            self.notify(self.operator.note, severity="warning")
            self.refresh_views("controls")
            return
        self.speed = reply.speed
        self._execute(reply.candidate)

    # --- auto mode (tui.auto): each handler runs beside the shell's for the same message --

    def on_robot_view_auto(self, _: RobotView.Auto) -> None:
        if self.auto is not None:
            self.auto_off("switched off (A)")
            return
        robot, kind = self.target, self._target_kind()
        if not kind:
            self.notify("No robot for auto mode: no bridge state seen", severity="warning")
            return

        def start() -> None:
            self.auto = Auto(robot)
            self.log_line(f"auto mode on {robot}: its suggestions until the stop rule", "warning")
            self.ask_suggestion(robot)
            self.refresh_views("controls")

        self._asked_on_a_nao(
            kind,
            f"Play [b]{robot}[/]'s suggestions on the [b red]real NAO[/] one after another "
            "until the stop rule?\nStand by it, hand on the e-stop, and hold "
            f"[b]{PRESENCE_KEY}[/] throughout: letting go ends auto mode.",
            start,
        )

    def on_suggest_answered(self, m: SuggestAnswered) -> None:
        auto = self.auto
        if auto is None or m.robot != auto.robot:
            return
        if m.reply is None:
            self.auto_off(f"no suggestion: {m.reason}")
            return
        step = auto.on_suggestion(m.reply)
        if step.action == "stop":
            self.auto_off(step.why)
        elif self.target != auto.robot:
            self.auto_off(f"the target is {self.target or 'none'} now, not {auto.robot}")
        elif step.action == "play":
            auto.sent(m.reply)
            self.speed = m.reply.speed
            if not self._execute(step.candidate, confirm=False):
                self.auto_off(f"{step.candidate} could not be run: {self.operator.note}")

    def on_outcome_seen(self, m: OutcomeSeen) -> None:
        if self.auto is not None:
            step = self.auto.on_outcome(m.outcome)
            if step.action == "stop":
                self.auto_off(step.why)

    def on_execution_answered(self, m: ExecutionAnswered) -> None:
        if self.auto is not None and m.robot == self.auto.robot and m.accepted is None:
            self.auto_off(f"{m.robot} refused ({m.code}): {m.reason}")

    def on_hold_note(self, m: HoldNote) -> None:
        if self.auto is not None and m.severity == "error":  # the dead-man let go, unheld
            self.auto_off(m.text)

    def _execute(self, cid: str, confirm: bool = True) -> bool:
        """Run ``cid`` on the target robot at the chosen speed; on a real NAO, asked
        first unless ``confirm`` is off (auto mode asked once, when it started). False if
        it is not even asked for (no robot, or the speed is not offered: it says why)."""
        robot, kind = self.target, self._target_kind()
        if not kind:
            self.notify("No robot to run on: no bridge state seen", severity="warning")
            return False
        if not self._speed_offered(cid):
            return False
        speed = self.speed

        def send() -> None:
            job = self.operator.execute(cid, robot, kind, speed)
            self.refresh_views("controls")
            self._in_thread(job, "execute")

        if not confirm:
            send()
            return True
        self._asked_on_a_nao(
            kind,
            f"Run [b]{cid}[/] on the [b red]real NAO[/] [b]{robot}[/] at speed "
            f"{speed:g}?\nThe robot will move. Stand by it, hand on the e-stop.\n"
            f"Then hold [b]{PRESENCE_KEY}[/]: it moves only while you hold it.",
            send,
        )
        return True

    def on_acting_view_posture(self, m: ActingView.Posture) -> None:
        """A posture key (``stand`` from the floor too: the robot gets up); on a real NAO,
        asked first."""
        robot, kind = self.target, self._target_kind()
        if not kind:
            self.notify("No robot for a posture command: no bridge state seen", severity="warning")
            return
        what = POSTURE_KEYS[m.key][2]
        self._asked_on_a_nao(
            kind,
            f"{what.format(f'the [b red]real NAO[/] [b]{robot}[/]')}?\n"
            "The robot will move. Clear the space around it.",
            lambda: self._in_thread(partial(self.operator.posture, robot, kind, m.key), "posture"),
        )

    def on_acting_view_reset_estop(self, _: ActingView.ResetEstop) -> None:
        """Release the target robot's latched e-stop, once the operator confirms."""
        robot = self._robot()
        if robot is None or robot.state is None or not robot.state.estop:
            self.notify("No latched e-stop on the target robot", severity="information")
            return
        name = robot.name
        question = (
            f"Reset the e-stop of [b]{name}[/] ({escape(robot.state.estop)})?\n"
            "Nothing moves on a reset; executions and postures can then be asked for again."
        )

        def confirmed(yes: bool | None) -> None:
            if yes:
                self._in_thread(partial(self.operator.reset, name), "reset")

        self.push_screen(ConfirmNao(question, "reset the e-stop"), confirmed)

    def on_acting_view_target(self, _: ActingView.Target) -> None:
        names = self.robots.names()
        if names:
            i = names.index(self.target) if self.target in names else -1
            self.target = names[(i + 1) % len(names)]
        self.refresh_views("robot")

    def on_acting_view_speed(self, m: ActingView.Speed) -> None:
        """Step through the speeds on offer: the selected candidate's validated ones, or
        (none selected) the gate's, within the maxima."""
        top = self._top_speed()
        choices = self._offered(self.gate_view.selected) or tuple(
            s for s in self.run_picture.speeds if s <= top
        )
        if choices:
            self.speed = offer.step(choices, self.speed, m.step)
            self.refresh_views("controls")

    def _chosen(self, cid: str) -> str:
        if not cid:
            self.notify("No candidate selected (Gate view)", severity="warning")
        return cid

    def _speed_offered(self, cid: str) -> bool:
        """Whether the chosen speed is offered for ``cid``: validated by the gate and open on
        the robot's speed ramp (else say which it is not)."""
        on_offer = self._offered(cid)
        if self.speed in on_offer:
            return True
        view = self.candidates.views.get(cid)
        note = offer.refusal(cid, view, self.speed, on_offer, self._top_speed())
        self.operator.note = note
        self.notify(note, severity="warning")
        self.refresh_views("controls")
        return False

    def _asked_on_a_nao(self, kind: str, question: str, act: Callable[[], object]) -> None:
        """``act`` at once on a mock; on a real NAO only once the operator says yes."""
        if kind != Target.NAO:
            act()
            return

        def confirmed(yes: bool | None) -> None:
            if yes:
                act()

        self.push_screen(ConfirmNao(question), confirmed)

    def _in_thread(self, job: Callable[[], None], group: str) -> None:
        """Run one of the operator's blocking requests off the UI thread."""
        self.run_worker(job, thread=True, group=group, exit_on_error=False)

    # --- the global keys -----------------------------------------------------------------

    def action_estop(self) -> None:
        self.report(self.operator.estop())
        self.auto_off("the e-stop")

    def action_present(self) -> None:
        """The presence key, pressed or repeated by the terminal (see :mod:`tui.presence`)."""
        if self.operator.confirm_presence():
            self.refresh_views("controls")

    def action_view(self, name: str) -> None:
        self.tabs.active = name

    def action_keys(self) -> None:
        """Show or hide the keys of the view shown (and the global ones)."""
        if self.screen.query("HelpPanel"):
            self.action_hide_help_panel()
        else:
            self.action_show_help_panel()

    async def action_quit(self) -> None:
        if self.operator.must_stop_to_quit():
            self.log_line("quitting during an execution: e-stop first", "warning")
            await asyncio.to_thread(self.operator.stop_all, "the operator console quit")
        self.exit()
