"""Auto mode: a robot's suggestions played one after another until the stop rule, with a
person's hand on it (the paper's "full automation of the transfer").

Each play is an execution as any other (a ticket, the speed ramp, the bridge's checks,
the dead-man); the next is played only once the evolver has counted the last one (a
suggestion with more plays than when it went out). It ends at once on a fall, an abort
(an e-stop, a let-go dead-man, a lost link), a refusal, a measurement skipped, or the
stop rule; the console then says why. Pure: :mod:`tui.app` feeds it what comes in.
"""

from __future__ import annotations

from dataclasses import dataclass

from models.vocab import ExecutionState
from models.wire.robot_protocol import Outcome
from models.wire.suggestion import SuggestReply


@dataclass(frozen=True)
class Step:
    """What to do now: ``play`` a candidate, ``wait``, or ``stop`` (and why)."""

    action: str
    candidate: str = ""
    why: str = ""


WAIT = Step("wait")


@dataclass
class Auto:
    robot: str
    #: The plays counted when the last play went out (-1: none went out yet).
    sent_at: int = -1
    #: A play is out and not yet counted.
    out: bool = False

    def sent(self, reply: SuggestReply) -> None:
        self.sent_at, self.out = reply.plays, True

    def on_suggestion(self, reply: SuggestReply) -> Step:
        if reply.robot != self.robot:
            return WAIT
        if self.out and reply.plays > self.sent_at:
            self.out = False
        if self.out:
            return WAIT
        if reply.stop:
            return Step("stop", why=f"the stop rule: {reply.why}")
        return Step("play", reply.candidate)

    def on_outcome(self, o: Outcome) -> Step:
        """A final outcome on the robot: a fall or an abort ends auto mode."""
        if o.robot != self.robot or not o.final or o.state == ExecutionState.TRANSFERRED:
            return WAIT
        why = f": {o.reason}" if o.reason else ""
        return Step("stop", why=f"execution {o.execution} {o.state}{why}")
