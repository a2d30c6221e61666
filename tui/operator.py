"""The operator's keys, mixed into the console app: each acts on what the app shows and
hands any Zenoh request to a thread worker (:mod:`tui.link`)."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from rich.markup import escape
from textual import work

from models.gate.tickets import Ticket
from models.motion.keyframes import Motion
from models.vocab import Target
from models.wire.candidates import GateRequest
from models.wire.posture import PostureRequest, PostureTicketRequest
from models.wire.robot_protocol import ExecuteRequest
from tui.dialogs import ConfirmNao, RejectReason
from tui.heartbeat import HEARTBEAT_WAIT_S
from tui.messages import HoldNote, LinkNote
from tui.presence import PRESENCE_KEY, START_WAIT_S, needs_presence

if TYPE_CHECKING:  # the type checker sees the state and views the mixin acts on
    from tui.app import ConsoleBase as _Host
    from tui.link import Link
else:
    _Host = object

#: How fast the console stands a robot up (fraction of the joints' maximum speed).
STAND_UP_SPEED = 0.3
#: The posture keys: (command, posture, what the question on a NAO calls it).
POSTURE_KEYS = {
    "stand": ("posture", "StandInit", f"Stand {{}} up (StandInit at speed {STAND_UP_SPEED:g})"),
    "wake": ("wake", "", "Wake {} up (stiffen it where it is)"),
    "rest": ("rest", "", f"Rest {{}} (Crouch at speed {STAND_UP_SPEED:g}, then relax)"),
}


class OperatorActions(_Host):
    """Mixed into :class:`tui.app.DualsimApp`, whose state and views (its base
    :class:`tui.app.ConsoleBase`) it uses."""

    def action_estop(self) -> None:
        if self.link is None:
            self.note = "E-STOP could not be sent: no Zenoh session!"
            self.log_line(self.note, "error")
        else:
            self.link.heart.release()
            self.link.trigger_estop(f"e-stop key pressed by {self.options.operator}")
            self.note = "E-STOP sent to every robot ..."
            self.log_line("E-STOP sent", "warning")
        self.refresh_views("controls")

    def action_present(self) -> None:
        """The presence key, pressed or repeated by the terminal (see :mod:`tui.presence`)."""
        if self.link is not None:
            presence = self.link.heart.presence
            was = presence.present()
            presence.confirm()
            if not was:
                self.refresh_views("controls")

    def action_view(self, name: str) -> None:
        self.tabs.active = name

    def action_target(self) -> None:
        names = self.robots.names()
        if names:
            i = names.index(self.target) if self.target in names else -1
            self.target = names[(i + 1) % len(names)]
        self.refresh_views("robot")

    def action_speed(self, direction: int) -> None:
        """Step through the speeds on offer: the selected candidate's validated ones, or
        (none selected) the gate's, within the maxima."""
        top = self._top_speed()
        choices = self._offered(self.gate_view.selected) or tuple(
            s for s in self.run_picture.speeds if s <= top
        )
        if not choices:
            return
        if direction > 0:
            self.speed = next((s for s in choices if s > self.speed), choices[-1])
        else:
            self.speed = next((s for s in reversed(choices) if s < self.speed), choices[0])
        self.refresh_views("controls")

    def _chosen(self) -> str:
        cid = self.gate_view.selected
        if not cid:
            self.notify("No candidate selected (Gate view)", severity="warning")
        return cid

    def _target_kind(self) -> str:
        robot = self._robot()
        return robot.state.target if robot is not None and robot.state is not None else ""

    def action_approve(self) -> None:
        cid, kind = self._chosen(), self._target_kind()
        if cid and not kind:
            self.notify("No robot to approve for: no bridge state seen", severity="warning")
        elif cid and self._speed_offered(cid):
            self.gate(
                GateRequest(
                    "approve", cid, kind, self.speed, operator=self._op(), robot=self.target
                )
            )

    def _speed_offered(self, cid: str) -> bool:
        """Whether the chosen speed is offered for ``cid``: validated by the gate and open on
        the robot's speed ramp (else say which it is not)."""
        offered = self._offered(cid)
        if self.speed in offered:
            return True
        view = self.candidates.views.get(cid)
        validated = view is not None and self.speed in view.validated_speeds()
        why = "not open on this robot's speed ramp" if validated else "not validated"
        if offered:
            text = ", ".join(f"{s:g}" for s in offered)
            self.note = f"{cid} is {why} at speed {self.speed:g}: choose {text} (- +)"
        else:
            self.note = (
                f"{cid} is validated at no speed this robot may run (maximum {self._top_speed():g})"
            )
        self.notify(self.note, severity="warning")
        self.refresh_views("controls")
        return False

    def action_reject(self) -> None:
        cid = self._chosen()
        if cid:

            def rejected(reason: str | None) -> None:
                if reason:
                    self.gate(GateRequest("reject", cid, reason=reason, operator=self._op()))

            self.push_screen(RejectReason(cid), rejected)

    def action_revalidate(self) -> None:
        cid = self._chosen()
        if cid:
            self.gate(GateRequest("revalidate", cid, operator=self._op()))

    def action_execute(self) -> None:
        cid, robot, kind = self._chosen(), self.target, self._target_kind()
        if not cid:
            return
        if not kind:
            self.notify("No robot to run on: no bridge state seen", severity="warning")
            return
        if not self._speed_offered(cid):
            return
        speed = self.speed
        self._asked_on_a_nao(
            kind,
            f"Run [b]{cid}[/] on the [b red]real NAO[/] [b]{robot}[/] at speed "
            f"{speed:g}?\nThe robot will move. Stand by it, hand on the e-stop.\n"
            f"Then hold [b]{PRESENCE_KEY}[/]: it moves only while you hold it.",
            lambda: self._send(cid, robot, kind, speed),
        )

    def _asked_on_a_nao(self, kind: str, question: str, act: Callable[[], object]) -> None:
        """``act`` at once on a mock; on a real NAO only once the operator says yes."""
        if kind != Target.NAO:
            act()
            return

        def confirmed(yes: bool | None) -> None:
            if yes:
                act()

        self.push_screen(ConfirmNao(question), confirmed)

    def _send(self, cid: str, robot: str, kind: str, speed: float) -> None:
        held = self.tickets.pop(cid, None)
        if held is not None and (held[0].target, held[0].speed) != (kind, speed):
            held = None  # approved for another kind of robot or speed: ask again
        if held is not None and held[0].robot not in ("", robot):
            held = None  # bound to another robot: its ramp, not this one's
        self.note = f"Sending {cid} to {robot} at speed {speed:g} ..."
        self.refresh_views("controls")
        self.execute(cid, robot, kind, speed, held)

    def _op(self) -> str:
        return self.options.operator

    @work(thread=True, group="gate", exit_on_error=False)
    def gate(self, request: GateRequest) -> None:
        if self.link is None:
            self.post_message(LinkNote("no Zenoh session for the gate", "error"))
            return
        self.post_message(self.link.gate(request))

    @work(thread=True, group="execute", exit_on_error=False)
    def execute(
        self, cid: str, robot: str, kind: str, speed: float, held: tuple[Ticket, Motion] | None
    ) -> None:
        """Approve (unless an unused ticket fits), hold the heartbeat, ask the bridge."""
        link = self.link
        if link is None:
            self.post_message(LinkNote("no Zenoh session to execute with", "error"))
            return
        if held is None:
            approval = link.gate(
                GateRequest("approve", cid, kind, speed, operator=self._op(), robot=robot)
            )
            if not approval.ok:
                self.post_message(approval)
                return
            ticket, motion = approval.reply.ticket, approval.reply.motion
            if ticket is None or motion is None:
                self.post_message(LinkNote(f"the gate approved {cid} without a ticket", "error"))
                return
            held = ticket, motion
            self.post_message(LinkNote(f"{cid} approved for {kind} at {speed:g}", "info"))
        ticket, motion = held
        if not self._hold(link, robot, kind, f"run {cid}"):
            return
        answer = link.execute(robot, ExecuteRequest(motion, ticket, kind, speed))
        if answer.accepted is None and not self.running_ours():
            link.heart.release()
        self.post_message(answer)

    def action_stand_up(self) -> None:
        """Go to StandInit (from the floor too: the robot gets up); on a real NAO, asked."""
        self.action_posture("stand")

    def action_posture(self, key: str) -> None:
        """A posture key (``stand``, ``wake``, ``rest``): on a real NAO, asked first."""
        robot, kind = self.target, self._target_kind()
        if not kind:
            self.notify("No robot for a posture command: no bridge state seen", severity="warning")
            return
        command, posture, what = POSTURE_KEYS[key]
        self._asked_on_a_nao(
            kind,
            f"{what.format(f'the [b red]real NAO[/] [b]{robot}[/]')}?\n"
            "The robot will move. Clear the space around it.",
            lambda: self.posture(robot, kind, command, posture),
        )

    @work(thread=True, group="posture", exit_on_error=False)
    def posture(self, robot: str, kind: str, command: str, posture: str) -> None:
        """Hold the heartbeat for the bridge (on a NAO: once the operator holds the
        presence key), ask the evolver for a posture ticket, ask the bridge for the
        posture, report what it did."""
        link = self.link
        if link is None:
            self.post_message(LinkNote("no Zenoh session for a posture command", "error"))
            return
        what = f"{command} {posture}".strip()
        self.post_message(LinkNote(f"asking {robot} to {what}", "info"))
        if not self._hold(link, robot, kind, what):
            return
        asked = PostureTicketRequest(robot, kind, command, posture, STAND_UP_SPEED, self._op())
        ticket, why = link.posture_ticket(asked)
        if ticket is None:
            link.heart.release()
            self.post_message(LinkNote(f"no posture ticket for {robot}: {why}", "error"))
            return
        request = PostureRequest(command, posture, STAND_UP_SPEED, self._op(), ticket)
        answer = link.posture(robot, request)
        if not self.running_ours():
            link.heart.release()
        self.post_message(answer)

    def action_reset_estop(self) -> None:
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
                self.reset_estop(name)

        self.push_screen(ConfirmNao(question, "reset the e-stop"), confirmed)

    @work(thread=True, group="reset", exit_on_error=False)
    def reset_estop(self, robot: str) -> None:
        if self.link is None:
            self.post_message(LinkNote("no Zenoh session to reset the e-stop with", "error"))
            return
        self.post_message(self.link.reset(robot))

    def _hold(self, link: Link, robot: str, kind: str, what: str) -> bool:
        """Hold the heartbeat for ``robot`` (from a thread worker); where hold-to-run
        applies, first wait for the operator to hold the presence key (False: nobody did,
        or the hold was let go, and nothing is asked of the bridge)."""
        needs = needs_presence(kind, self.options.hold_on_mock)
        holding = time.monotonic()
        link.heart.hold(robot, needs)
        why = ""
        if needs:
            self.post_message(
                HoldNote(f"Hold {PRESENCE_KEY} to {what} on {robot}: it moves only while you do")
            )
            if not link.heart.await_presence(robot, START_WAIT_S):
                why = f"nobody held {PRESENCE_KEY} within {START_WAIT_S:g} s"
        if not why and not link.heart.await_fresh(robot, holding, HEARTBEAT_WAIT_S):
            self.post_message(LinkNote(f"{robot} does not show our heartbeat; asking anyway"))
        if link.heart.holding != robot:  # let go meanwhile (the key, an e-stop)
            why = "stopped before it started"
        if why:
            link.heart.release()
            self.post_message(HoldNote(f"Did not {what} on {robot}: {why}", "error"))
        return not why

    async def action_quit(self) -> None:
        if self.link is not None and self.running_ours():
            self.log_line("quitting during an execution: e-stop first", "warning")
            await asyncio.to_thread(self.link.estop, "the operator console quit")
        self.exit()
