"""What each reply to the operator's requests means (on the UI thread): the log line and
alert the console shows (:class:`Report`), the note under the Robot view's controls, the
tickets kept and the executions taken as this console's. :class:`tui.operator.Operator`
is built on it."""

from __future__ import annotations

from dataclasses import dataclass

from models.gate.tickets import Ticket
from models.motion.keyframes import Motion
from tui.messages import (
    EstopAnswered,
    ExecutionAnswered,
    GateAnswered,
    HoldNote,
    PostureAnswered,
    ResetAnswered,
)


@dataclass(frozen=True)
class Report:
    """What the console says about a request or a reply: a log line, and an alert (with
    its title) for what the operator must not miss."""

    line: str
    severity: str = "info"
    alert: str = ""
    title: str = ""


class Replies:
    """The state the replies change (the operator's): see the module's docstring."""

    #: Unused approvals, by candidate: an execute that fits one asks the gate no more.
    tickets: dict[str, tuple[Ticket, Motion]]
    #: Executions this console started, in order (their heartbeat is ours to send).
    ours: list[str]
    #: The last refusal, stop or prompt, shown under the Robot view's controls.
    note: str

    def gate_answered(self, m: GateAnswered) -> Report | None:
        if not m.ok:
            self.note = f"The gate refused {m.verb} of {m.candidate}: {m.reason}"
            line = f"gate refused {m.verb} of {m.candidate}: {m.reason}"
            return Report(line, "error", m.reason, f"{m.verb} refused")
        ticket, motion = m.reply.ticket, m.reply.motion
        if m.verb != "approve" or ticket is None or motion is None:
            return None
        self.tickets[m.candidate] = (ticket, motion)
        return Report(f"{m.candidate} approved for {ticket.target} at {ticket.speed:g}")

    def execution_answered(self, m: ExecutionAnswered) -> Report:
        a = m.accepted
        if a is not None:
            self.ours.append(a.execution)
            self.note = f"{m.robot} accepted execution {a.execution}: about {a.duration_s:.0f} s"
            return Report(f"{m.robot} runs {a.candidate} at speed {a.speed:g} as {a.execution}",
                          "good")  # fmt: skip
        self.note = f"Refused by {m.robot} ({m.code}): {m.reason}"
        line = f"{m.robot} refused {m.candidate} ({m.code}): {m.reason}"
        return Report(line, "error", m.reason, f"{m.robot} refused ({m.code})")

    def posture_answered(self, m: PostureAnswered) -> Report:
        done = m.done
        if done is not None:
            result = "reached" if done.reached else "not reached"
            self.note = f"{m.robot}: {done.posture or done.command} {result} (now {done.now})"
            return Report(self.note, "good" if done.reached else "warning")
        self.note = f"{m.robot} refused the posture command ({m.code}): {m.reason}"
        return Report(self.note, "error", m.reason, f"{m.robot} refused ({m.code})")

    def reset_answered(self, m: ResetAnswered) -> Report:
        if m.done is not None:
            was = f" (it was: {m.done.was})" if m.done.was else " (none was latched)"
            self.note = f"{m.robot}: e-stop reset{was}; nothing moved"
            return Report(self.note, "good")
        self.note = f"{m.robot} refused the e-stop reset ({m.code}): {m.reason}"
        return Report(self.note, "error", m.reason, f"{m.robot} refused the reset")

    def estop_answered(self, m: EstopAnswered) -> Report:
        if not m.acks:
            self.note = "E-STOP: no bridge acknowledged it!"
            return Report(self.note, "error", self.note)
        names = ", ".join(
            f"{a.robot} (execution {a.execution})" if a.execution else a.robot for a in m.acks
        )
        self.note = (
            f"E-STOP acknowledged by {names} in {1000 * m.latency_s:.0f} ms; "
            "latched until reset (ctrl+r)"
        )
        return Report(self.note, "warning")

    def hold_noted(self, m: HoldNote) -> Report:
        """What hold-to-run asks of the operator, or why a motion did not start."""
        self.note = m.text
        return Report(m.text, m.severity, m.text if m.severity == "error" else "")
