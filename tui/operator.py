"""The operator's side of the console, without Textual: the Zenoh link, the tickets the
gate signed, the executions this console started, the operator heartbeat that holds a
robot's dead-man, and what each request's reply means.

The app is given one (:func:`tui.cli.make_app` builds it): it runs the blocking methods
in thread workers, calls the others from its event loop, and shows the :class:`Report`
they return. What the operator's threads have to say reaches the app only as messages
(:mod:`tui.messages`), through the ``post`` it attaches. So a test drives the whole of it
with a fake link and no app.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import zenoh
from textual.message import Message

from models.errors import InputError
from models.gate.tickets import Ticket
from models.motion.keyframes import Motion
from models.wire.candidates import GateRequest
from models.wire.posture import PostureRequest, PostureTicketRequest
from models.wire.robot_protocol import ExecuteRequest, Outcome
from models.wire.suggestion import (
    MEASURE_VERB,
    SUGGEST_VERB,
    Measurement,
    SuggestReply,
    SuggestRequest,
)
from models.wire.telemetry import Status
from runtime.sockets import listening
from tui.heartbeat import HEARTBEAT_WAIT_S
from tui.link import Link
from tui.messages import (
    HoldNote,
    LinkNote,
    MeasureAnswered,
    SuggestAnswered,
)
from tui.options import ConsoleOptions
from tui.presence import PRESENCE_KEY, START_WAIT_S, Deadman, needs_presence
from tui.replies import Replies, Report

#: How fast the console stands a robot up (fraction of the joints' maximum speed).
STAND_UP_SPEED = 0.3
#: The posture keys: (command, posture, what the question on a NAO calls it).
POSTURE_KEYS = {
    "stand": ("posture", "StandInit", f"Stand {{}} up (StandInit at speed {STAND_UP_SPEED:g})"),
    "wake": ("wake", "", "Wake {} up (stiffen it where it is)"),
    "rest": ("rest", "", f"Rest {{}} (Crouch at speed {STAND_UP_SPEED:g}, then relax)"),
}

Post = Callable[[Message], object]
#: An approval's ticket and the motion it signs.
Held = tuple[Ticket, Motion]
#: Opens the link (blocking); the test's fake stands in for it.
LinkOpener = Callable[[ConsoleOptions, Post], Link]
Loop = Callable[[], None]


def open_link(options: ConsoleOptions, post: Post) -> Link:
    """The console's Zenoh session, opened (blocking)."""
    if options.zenoh is None:
        raise InputError("no Zenoh options to open a session with")
    link = Link(
        options.zenoh.apply(zenoh.Config),
        post,
        options.run,
        options.operator,
        options.hold_window_s,
    )
    link.open()
    return link


def _nowhere(_: Message) -> None:
    """Where messages go before an app attaches (and in tests that do not look)."""


class Operator(Replies):
    """The operator's requests and their state; see the module's docstring."""

    def __init__(self, options: ConsoleOptions, opener: LinkOpener = open_link) -> None:
        self.options, self._open = options, opener
        self._post: Post = _nowhere
        self.link: Link | None = None
        #: Unused approvals, by candidate: an execute that fits one asks the gate no more.
        self.tickets: dict[str, Held] = {}
        #: Executions this console started, in order (their heartbeat is ours to send).
        self.ours: list[str] = []
        self._ended: set[str] = set()
        #: The last refusal, stop or prompt, shown under the Robot view's controls.
        self.note = ""

    def attach(self, post: Post) -> None:
        """Where the operator's messages go: the app's ``post_message`` (thread-safe)."""
        self._post = post

    # --- the link --------------------------------------------------------------------

    def connect(self) -> tuple[Loop, ...]:
        """Open the link (blocking: it can take a while) and return its loops, each to run
        in a thread of its own; none if it did not open (a message says why)."""
        try:
            link = self._open(self.options, self._post)
        except (zenoh.ZError, InputError) as exc:
            self._post(LinkNote(f"cannot open the Zenoh session: {exc}", "error"))
            return ()
        level, line = listening("the console")
        self._post(LinkNote(line, "warning" if level >= logging.WARNING else "info"))
        self.link = link
        return link.stopper, link.pump, link.beat, link.poll

    def close(self) -> None:
        """Close the link (blocking), which ends its loops."""
        if self.link is not None:
            self.link.close()

    def status(self) -> list[Status]:
        """The followed run's status, asked now (blocking)."""
        return self.link.status() if self.link is not None else []

    # --- the heartbeat -------------------------------------------------------------------

    def pet(self) -> None:
        """The UI's timer: its event loop is alive, so the heartbeat may go on."""
        if self.link is not None:
            self.link.heart.pet()

    def confirm_presence(self) -> bool:
        """The presence key, pressed or repeated; True if the operator was not present
        before (the controls say so now)."""
        if self.link is None:
            return False
        presence = self.link.heart.presence
        was = presence.present()
        presence.confirm()
        return not was

    @property
    def beating(self) -> bool:
        """The console sends the operator heartbeat (held, and not waiting for a person)."""
        heart = self.link.heart if self.link is not None else None
        return heart is not None and bool(heart.holding) and not heart.waiting

    def deadman(self, kind: str) -> Deadman | None:
        """What holds the dead-man of a robot of ``kind`` (None: no kind known yet)."""
        if not kind:
            return None
        heart = self.link.heart if self.link is not None else None
        return Deadman(
            needs_presence(kind, self.options.hold_on_mock),
            heart is not None and heart.presence.present(),
            heart is not None and heart.waiting,
        )

    def ticket_notes(self, now: float) -> dict[str, str]:
        """The unused tickets that have not expired (the rest are dropped), described."""
        for cid, (ticket, _) in list(self.tickets.items()):
            if ticket.expires <= now:
                del self.tickets[cid]
        return {
            cid: f"{t.target} at speed {t.speed:g}, expires in {t.expires - now:.0f} s"
            for cid, (t, _) in self.tickets.items()
        }

    def running_ours(self) -> list[str]:
        """This console's executions that have not ended (as far as outcomes tell)."""
        return [e for e in self.ours if e not in self._ended]

    def outcome(self, o: Outcome) -> None:
        """An outcome the console took as news: the end of one of ours is noted, and the
        heartbeat let go with the last one."""
        if not o.final or o.execution not in self.ours:
            return
        self._ended.add(o.execution)
        why = f": {o.reason}" if o.reason else ""
        self.note = f"Execution {o.execution}: {o.state}{why}"
        if self.link is not None and not self.running_ours():
            self.link.heart.release()

    def robot_gone(self, robot: str) -> None:
        """A bridge went away: nobody is left to hear a heartbeat held for it."""
        if self.link is not None and self.link.heart.holding == robot:
            self.link.heart.release()
            self.note = f"The bridge for {robot} went away during the execution"

    # --- the e-stop ----------------------------------------------------------------------

    def estop(self) -> Report:
        """The e-stop key: let go of the heartbeat and have the link's stopper thread
        send the stop at once (it waits for nothing on this thread)."""
        if self.link is None:
            self.note = "E-STOP could not be sent: no Zenoh session!"
            return Report(self.note, "error")
        self.link.heart.release()
        self.link.trigger_estop(f"e-stop key pressed by {self.options.operator}")
        self.note = "E-STOP sent to every robot ..."
        return Report("E-STOP sent", "warning")

    def must_stop_to_quit(self) -> bool:
        """One of our executions runs: quitting sends an e-stop first."""
        return self.link is not None and bool(self.running_ours())

    def stop_all(self, reason: str) -> None:
        """Stop every robot and wait for the acknowledgements (blocking)."""
        if self.link is not None:
            self.link.estop(reason)

    # --- requests (blocking: from thread workers) ------------------------------------------

    def approve(self, cid: str, kind: str, speed: float, robot: str) -> None:
        self._gate(GateRequest("approve", cid, kind, speed, operator=self._op, robot=robot))

    def reject(self, cid: str, reason: str) -> None:
        self._gate(GateRequest("reject", cid, reason=reason, operator=self._op))

    def revalidate(self, cid: str) -> None:
        self._gate(GateRequest("revalidate", cid, operator=self._op))

    def _gate(self, request: GateRequest) -> None:
        if self.link is None:
            self._post(LinkNote("no Zenoh session for the gate", "error"))
            return
        self._post(self.link.gate(request))

    def execute(self, cid: str, robot: str, kind: str, speed: float) -> Loop:
        """Take the unused ticket that fits, if one does, and say the execution goes out
        (on the UI thread); return the request itself, to run in a thread worker."""
        held = self.tickets.pop(cid, None)
        if held is not None and (held[0].target, held[0].speed) != (kind, speed):
            held = None  # approved for another kind of robot or speed: ask again
        if held is not None and held[0].robot not in ("", robot):
            held = None  # bound to another robot: its ramp, not this one's
        self.note = f"Sending {cid} to {robot} at speed {speed:g} ..."
        return lambda: self._execute(cid, robot, kind, speed, held)

    def _execute(self, cid: str, robot: str, kind: str, speed: float, held: Held | None) -> None:
        """Approve (unless an unused ticket fits), hold the heartbeat, ask the bridge."""
        link = self.link
        if link is None:
            self._post(LinkNote("no Zenoh session to execute with", "error"))
            return
        if held is None:
            request = GateRequest("approve", cid, kind, speed, operator=self._op, robot=robot)
            approval = link.gate(request)
            if not approval.ok:
                self._post(approval)
                return
            ticket, motion = approval.reply.ticket, approval.reply.motion
            if ticket is None or motion is None:
                self._post(LinkNote(f"the gate approved {cid} without a ticket", "error"))
                return
            held = ticket, motion
            self._post(LinkNote(f"{cid} approved for {kind} at {speed:g}", "info"))
        ticket, motion = held
        if not self._hold(link, robot, kind, f"run {cid}"):
            return
        answer = link.execute(robot, ExecuteRequest(motion, ticket, kind, speed))
        if answer.accepted is None and not self.running_ours():
            link.heart.release()
        self._post(answer)

    def posture(self, robot: str, kind: str, key: str) -> None:
        """A posture key (:data:`POSTURE_KEYS`): hold the heartbeat for the bridge (on a
        NAO once the operator holds the presence key), ask the evolver for a posture
        ticket, ask the bridge for the posture, post what it did."""
        link = self.link
        if link is None:
            self._post(LinkNote("no Zenoh session for a posture command", "error"))
            return
        command, posture, _ = POSTURE_KEYS[key]
        what = f"{command} {posture}".strip()
        self._post(LinkNote(f"asking {robot} to {what}", "info"))
        if not self._hold(link, robot, kind, what):
            return
        asked = PostureTicketRequest(robot, kind, command, posture, STAND_UP_SPEED, self._op)
        ticket, why = link.posture_ticket(asked)
        if ticket is None:
            link.heart.release()
            self._post(LinkNote(f"no posture ticket for {robot}: {why}", "error"))
            return
        answer = link.posture(
            robot, PostureRequest(command, posture, STAND_UP_SPEED, self._op, ticket)
        )
        if not self.running_ours():
            link.heart.release()
        self._post(answer)

    def suggest(self, robot: str, speed: float) -> None:
        """Ask the evolver for ``robot``'s next play at ``speed`` (0: its ramp's first)."""
        if self.link is None:
            self._post(LinkNote("no Zenoh session to ask for a suggestion", "error"))
            return
        asked = SuggestRequest(robot, speed).encode()
        reply, why = self.link.ask_gate(SUGGEST_VERB, asked, SuggestReply.decode)
        self._post(SuggestAnswered(robot, reply, why))

    def measure(self, robot: str, execution: str, ball_m: float) -> None:
        """Tell the evolver how far the ball went in one of ``robot``'s plays."""
        if self.link is None:
            self._post(LinkNote("no Zenoh session to record a measurement", "error"))
            return
        told = Measurement(robot, execution, ball_m, self._op).encode()
        stored, why = self.link.ask_gate(MEASURE_VERB, told, Measurement.decode)
        self._post(MeasureAnswered(robot, stored, why))

    def reset(self, robot: str) -> None:
        """Release ``robot``'s latched e-stop (nothing moves)."""
        if self.link is None:
            self._post(LinkNote("no Zenoh session to reset the e-stop with", "error"))
            return
        self._post(self.link.reset(robot))

    def _hold(self, link: Link, robot: str, kind: str, what: str) -> bool:
        """Hold the heartbeat for ``robot``; where hold-to-run applies, first wait for the
        operator to hold the presence key (False: nobody did, or the hold was let go, and
        nothing is asked of the bridge)."""
        needs = needs_presence(kind, self.options.hold_on_mock)
        holding = time.monotonic()
        link.heart.hold(robot, needs)
        why = ""
        if needs:
            self._post(
                HoldNote(f"Hold {PRESENCE_KEY} to {what} on {robot}: it moves only while you do")
            )
            if not link.heart.await_presence(robot, START_WAIT_S):
                why = f"nobody held {PRESENCE_KEY} within {START_WAIT_S:g} s"
        if not why and not link.heart.await_fresh(robot, holding, HEARTBEAT_WAIT_S):
            self._post(LinkNote(f"{robot} does not show our heartbeat; asking anyway"))
        if link.heart.holding != robot:  # let go meanwhile (the key, an e-stop)
            why = "stopped before it started"
        if why:
            link.heart.release()
            self._post(HoldNote(f"Did not {what} on {robot}: {why}", "error"))
        return not why

    @property
    def _op(self) -> str:
        return self.options.operator
