"""What the console does with the replies to the operator's requests (the gate's verbs,
executions, postures, the e-stop), mixed into the console app next to the keys that sent
them (:mod:`tui.operator`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from tui.messages import (
    CandidateChanged,
    EstopAnswered,
    ExecutionAnswered,
    GateAnswered,
    PostureAnswered,
    ResetAnswered,
)

if TYPE_CHECKING:  # the type checker sees the state and views the mixin acts on
    from tui.app import ConsoleBase as _Host
else:
    _Host = object


class ReplyHandlers(_Host):
    """Mixed into :class:`tui.app.DualsimApp`, whose state and views (its base
    :class:`tui.app.ConsoleBase`) it uses."""

    def on_gate_answered(self, m: GateAnswered) -> None:
        if not m.ok:
            self.note = f"The gate refused {m.verb} of {m.candidate}: {m.reason}"
            self.log_line(f"gate refused {m.verb} of {m.candidate}: {m.reason}", "error")
            self.refresh_views("controls")
            self.notify(m.reason, title=f"{m.verb} refused", severity="error")
            return
        reply = m.reply
        if m.verb == "approve" and reply.ticket is not None and reply.motion is not None:
            self.tickets[m.candidate] = (reply.ticket, reply.motion)
            self.log_line(
                f"{m.candidate} approved for {reply.ticket.target} at {reply.ticket.speed:g}"
            )
        if reply.candidate is not None:
            self.on_candidate_changed(CandidateChanged(reply.candidate))

    def on_execution_answered(self, m: ExecutionAnswered) -> None:
        if m.accepted is not None:
            a = m.accepted
            self.ours.append(a.execution)
            self.note = f"{m.robot} accepted execution {a.execution}: about {a.duration_s:.0f} s"
            self.log_line(
                f"{m.robot} runs {a.candidate} at speed {a.speed:g} as {a.execution}", "good"
            )
            self.tabs.active = "robot"
        else:
            self.note = f"Refused by {m.robot} ({m.code}): {m.reason}"
            self.log_line(f"{m.robot} refused {m.candidate} ({m.code}): {m.reason}", "error")
            self.notify(m.reason, title=f"{m.robot} refused ({m.code})", severity="error")
        self.refresh_views("controls")

    def on_posture_answered(self, m: PostureAnswered) -> None:
        done = m.done
        if done is not None:
            result = "reached" if done.reached else "not reached"
            self.note = f"{m.robot}: {done.posture or done.command} {result} (now {done.now})"
            self.log_line(self.note, "good" if done.reached else "warning")
        else:
            self.note = f"{m.robot} refused the posture command ({m.code}): {m.reason}"
            self.log_line(self.note, "error")
            self.notify(m.reason, title=f"{m.robot} refused ({m.code})", severity="error")
        self.refresh_views("controls")

    def on_reset_answered(self, m: ResetAnswered) -> None:
        if m.done is not None:
            was = f" (it was: {m.done.was})" if m.done.was else " (none was latched)"
            self.note = f"{m.robot}: e-stop reset{was}; nothing moved"
            self.log_line(self.note, "good")
        else:
            self.note = f"{m.robot} refused the e-stop reset ({m.code}): {m.reason}"
            self.log_line(self.note, "error")
            self.notify(m.reason, title=f"{m.robot} refused the reset", severity="error")
        self.refresh_views("controls")

    def on_estop_answered(self, m: EstopAnswered) -> None:
        if m.acks:
            names = ", ".join(
                f"{a.robot} (execution {a.execution})" if a.execution else a.robot for a in m.acks
            )
            self.note = (
                f"E-STOP acknowledged by {names} in {1000 * m.latency_s:.0f} ms; "
                "latched until reset (ctrl+r)"
            )
            self.log_line(self.note, "warning")
        else:
            self.note = "E-STOP: no bridge acknowledged it!"
            self.log_line(self.note, "error")
            self.notify(self.note, severity="error")
        self.refresh_views("controls")
