"""What the Zenoh side tells the UI: one small Textual message per event.

They are posted from the link's worker threads (``post_message`` is thread-safe)
and handled on the UI thread; each carries decoded, validated data only.
"""

from __future__ import annotations

from textual.message import Message

from models.wire.candidates import CandidateView, GateReply
from models.wire.posture import PostureDone
from models.wire.reset import ResetDone
from models.wire.robot_protocol import Accepted, EstopAck, Outcome, RobotState
from models.wire.suggestion import Measurement, SuggestReply
from models.wire.telemetry import Progress, Status


class StatusReply(Message):
    """A run's status answered (one per run that replied)."""

    def __init__(self, status: Status) -> None:
        super().__init__()
        self.status = status


class NoEvolver(Message):
    """A status request that no evolver answered."""


class ProgressMade(Message):
    def __init__(self, progress: Progress) -> None:
        super().__init__()
        self.progress = progress


class CandidateChanged(Message):
    def __init__(self, view: CandidateView) -> None:
        super().__init__()
        self.view = view


class CandidatesListed(Message):
    """The gate's whole list (catching up)."""

    def __init__(self, views: list[CandidateView]) -> None:
        super().__init__()
        self.views = views


class WorkerPresence(Message):
    def __init__(self, engine: str, worker: str, alive: bool) -> None:
        super().__init__()
        self.engine, self.worker, self.alive = engine, worker, alive


class RobotPresence(Message):
    """A bridge's liveliness token appeared or went away."""

    def __init__(self, robot: str, present: bool) -> None:
        super().__init__()
        self.robot, self.present = robot, present


class RobotStateSeen(Message):
    def __init__(self, state: RobotState) -> None:
        super().__init__()
        self.state = state


class OutcomeSeen(Message):
    def __init__(self, outcome: Outcome) -> None:
        super().__init__()
        self.outcome = outcome


class GateAnswered(Message):
    """A gate verb's reply: ``ok`` with the reply, or refused with the evolver's reason."""

    def __init__(self, verb: str, candidate: str, ok: bool, reply: GateReply, reason: str):
        super().__init__()
        self.verb, self.candidate, self.ok = verb, candidate, ok
        self.reply, self.reason = reply, reason


class ExecutionAnswered(Message):
    """The bridge accepted an execution, or refused it (``code`` and ``reason``)."""

    def __init__(
        self, robot: str, candidate: str, accepted: Accepted | None, code: str, reason: str
    ) -> None:
        super().__init__()
        self.robot, self.candidate, self.accepted = robot, candidate, accepted
        self.code, self.reason = code, reason


class SuggestAnswered(Message):
    """The evolver's next play for a robot (``reply``), or why it has none (``reason``)."""

    def __init__(self, robot: str, reply: SuggestReply | None, reason: str) -> None:
        super().__init__()
        self.robot, self.reply, self.reason = robot, reply, reason


class MeasureAnswered(Message):
    """The evolver stored a ball travel measured by hand (``measurement``), or why not."""

    def __init__(self, robot: str, measurement: Measurement | None, reason: str) -> None:
        super().__init__()
        self.robot, self.measurement, self.reason = robot, measurement, reason


class PostureAnswered(Message):
    """The bridge did a posture command (``done``), or refused it (``code``, ``reason``)."""

    def __init__(self, robot: str, done: PostureDone | None, code: str, reason: str) -> None:
        super().__init__()
        self.robot, self.done, self.code, self.reason = robot, done, code, reason


class ResetAnswered(Message):
    """The bridge released its latched e-stop (``done``), or refused (``code``, ``reason``)."""

    def __init__(self, robot: str, done: ResetDone | None, code: str, reason: str) -> None:
        super().__init__()
        self.robot, self.done, self.code, self.reason = robot, done, code, reason


class EstopAnswered(Message):
    """The acknowledgements of one e-stop (none: no bridge answered)."""

    def __init__(self, acks: list[EstopAck], latency_s: float) -> None:
        super().__init__()
        self.acks, self.latency_s = acks, latency_s


class LinkNote(Message):
    """Something worth a log line: a malformed message ignored, a failed request."""

    def __init__(self, text: str, severity: str = "warning") -> None:
        super().__init__()
        self.text, self.severity = text, severity


class HoldNote(Message):
    """What hold-to-run asks of the operator, or why a motion did not start or go on."""

    def __init__(self, text: str, severity: str = "warning") -> None:
        super().__init__()
        self.text, self.severity = text, severity
