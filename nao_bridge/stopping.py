"""How the bridge stops the robot: the latching e-stop and its reset, the operator's
dead-man, and why a posture move under way must end. Mixed into
:class:`nao_bridge.bridge.Bridge`, whose lock, latch, stopper and execution it uses.

The e-stop sets the latch and finishes the execution under way under the bridge's lock,
the lock its admission checks the latch under: an execution is either admitted before
(and aborted here) or refused after. The ``killAll`` goes to the stopper thread.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

import zenoh

from models.vocab import ExecutionState
from models.wire.codec import MessageError
from models.wire.reset import EstopReset, ResetDone
from models.wire.robot_protocol import EstopAck, Heartbeat, Refused
from nao_bridge.config import BridgeConfig
from nao_bridge.deadman import DeadMan
from nao_bridge.execution import Execution
from nao_bridge.latch import EstopLatch
from nao_bridge.safety import Refusal
from nao_bridge.stopper import Stopper

log = logging.getLogger("bridge")


class Stopping:
    config: BridgeConfig
    latch: EstopLatch
    stopper: Stopper
    deadman: DeadMan
    _lock: threading.Lock
    _current: Execution | None
    _complain: Callable[[str, str], None]

    def emergency_stop(
        self, reason: str, stopped: Callable[[EstopAck], None] | None = None
    ) -> None:
        """Stop now and latch; ``stopped`` is called with the acknowledgement once the
        robot has been told to stop. The latch is set, and the execution under way
        finished, under the lock admission holds: none can slip in between."""
        with self._lock:
            pressed = self.latch.press(reason)
            ex = self._current
            aborted = ex is not None and ex.finish(ExecutionState.ABORTED, f"e-stop: {reason}")
        ack = EstopAck(self.config.robot, aborted, ex.id if aborted and ex is not None else "")
        relax = aborted and self.config.play.relax_on_stop
        self.stopper.request(relax, None if stopped is None else lambda: stopped(ack))
        log.warning("e-stop (%s)%s", reason, "; latched" if pressed else "")
        self.latch.save()

    def handle_reset(self, payload: bytes | None) -> tuple[bool, bytes]:
        """A console's reset of the latched e-stop: it releases the latch, nothing else."""
        try:
            who = EstopReset.decode(payload).operator or "an operator"
        except MessageError as exc:
            return False, Refused("malformed", str(exc)).encode()
        with self._lock:
            was = self.latch.reset()
        if was:
            log.warning("%s reset the e-stop (%s); nothing moves until asked", who, was)
        return True, ResetDone(self.config.robot, was).encode()

    def _stop(self, ex: Execution, state: str, reason: str) -> bool:
        """Finish ``ex`` and have the stopper halt the robot at once."""
        if not ex.finish(state, reason):
            return False
        self.stopper.request(state == ExecutionState.ABORTED and self.config.play.relax_on_stop)
        return True

    def _posture_stop(self) -> Refusal | None:
        """Why a posture move under way must stop now: an e-stop, or the dead-man let go."""
        if self.latch.reason:
            return Refusal("estop", f"e-stop: {self.latch.reason}")
        lost = self.deadman.lost()
        return Refusal("heartbeat", lost) if lost else None

    def _on_heartbeat(self, sample: zenoh.Sample) -> None:
        try:
            beat = Heartbeat.decode(sample.payload.to_bytes())
        except MessageError as exc:
            self._complain("heartbeat", f"malformed heartbeat ignored: {exc}")
            return
        self.deadman.beat(beat.operator)

    def _watch(self, ex: Execution) -> None:
        """The dead-man: no heartbeat for longer than the timeout ends the execution."""
        lost = self.deadman.lost()
        if lost:
            self._stop(ex, ExecutionState.ABORTED, lost)
