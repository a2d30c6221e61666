"""What each event the console subscribes to becomes: one message for the UI, or none
(another run's). Pure, so the link's thread only queues, decodes and posts."""

from __future__ import annotations

from textual.message import Message

from models.wire.candidates import CandidateView
from models.wire.keys import ROBOT_TOKEN, RUN_CANDIDATE, WORKER_TOKEN
from models.wire.robot_protocol import Outcome, RobotState
from models.wire.telemetry import Progress
from tui.messages import (
    CandidateChanged,
    OutcomeSeen,
    ProgressMade,
    RobotPresence,
    RobotStateSeen,
    WorkerPresence,
)


def decode(kind: str, key: str, payload: bytes, run: str) -> Message | None:
    """The message for an event of ``kind`` on ``key`` while following ``run`` (raises
    :class:`models.errors.InputError` for a malformed one)."""

    if kind == "progress":
        p = Progress.decode(payload)
        return ProgressMade(p) if p.run == run else None
    if kind == "candidate":
        if RUN_CANDIDATE.parse(key)["run"] != run:
            return None
        return CandidateChanged(CandidateView.decode(payload))
    if kind == "state":
        return RobotStateSeen(RobotState.decode(payload))
    if kind == "outcome":
        return OutcomeSeen(Outcome.decode(payload))
    if kind == "worker":
        fields = WORKER_TOKEN.parse(key)
        return WorkerPresence(fields["engine"], fields["worker"], bool(payload))
    if kind == "robot":
        return RobotPresence(ROBOT_TOKEN.parse(key)["robot"], bool(payload))
    raise AssertionError(f"unknown event kind {kind}")
