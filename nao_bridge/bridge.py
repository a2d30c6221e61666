"""The bridge on the robot's key space: state out, ticketed executions in, stops always.

- ``state``: published at ``state_hz`` by one loop that also records the running
  execution's trajectory and finishes it as fallen, or aborted when the link drops.
- ``execute``: queries go from Zenoh's callback to one worker thread (a blocking
  callback would hold up every later query). Each is answered ``accepted`` or
  ``refused`` with the exact reason; only a request that passes every check in
  :meth:`Bridge.handle_execute` moves the robot (its ticket verified, its evolver saying
  it still stands, :mod:`nao_bridge.standing`), and its ticket is then used up. The
  robot plays the playback the ticket names (the gate's motion time and settle at the
  ticket's speed), nothing of the bridge's own.
- ``estop`` (put or query) and a lost operator heartbeat finish the execution at once
  and hand the ``killAll`` to a stopper thread, so a stop never waits behind anything.
  The e-stop latches (:mod:`nao_bridge.latch`): it is set under the lock admission
  checks it under, so nothing admitted after it starts, and everything is refused
  until a console resets it on ``reset`` (which moves nothing).
- ``posture``: ticketed posture commands (:mod:`nao_bridge.posture`); an e-stop cancels
  one under way.
- ``outcome/<execution>``: see :mod:`nao_bridge.outcome_board` (final outcomes kept on
  disk until the evolver acknowledges them); an execution a killed bridge left running is
  reported as aborted when it restarts (:mod:`nao_bridge.journal`).
"""

from __future__ import annotations

import logging
import threading
import time
import uuid
from dataclasses import replace

import numpy as np
import zenoh

from models.errors import InputError
from models.gate.tickets import PostureTicket, TicketError, UsedNonces, verify
from models.motion.timeline import Timeline
from models.robot.joints import JOINT_NAMES
from models.vocab import ExecutionState
from models.wire.codec import MessageError
from models.wire.keys import (
    ROBOT_ESTOP,
    ROBOT_EXECUTE,
    ROBOT_HEARTBEAT,
    ROBOT_POSTURE,
    ROBOT_RESET,
    ROBOT_STATE,
    ROBOT_TOKEN,
)
from models.wire.robot_protocol import (
    Accepted,
    ExecuteRequest,
    Refused,
)
from nao_bridge.config import BridgeConfig
from nao_bridge.deadman import DeadMan
from nao_bridge.estop import EstopKey
from nao_bridge.execution import Execution
from nao_bridge.health import FallLog
from nao_bridge.health import refusal as health_refusal
from nao_bridge.journal import Journal
from nao_bridge.latch import EstopLatch
from nao_bridge.naoqi import LinkDown, NaoqiError, NaoqiLink
from nao_bridge.outcome_board import OutcomeBoard
from nao_bridge.player import Player
from nao_bridge.posture import PostureDesk
from nao_bridge.reader import Reader, Reading
from nao_bridge.safety import Refusal, check_playback, check_speed, check_velocity
from nao_bridge.standing import confirm
from nao_bridge.state_message import robot_state
from nao_bridge.stopper import Stopper
from nao_bridge.stopping import Stopping
from runtime.inbox import Inbox
from runtime.throttle import Throttle

log = logging.getLogger("bridge")
#: How long an execute request waits for an ended execution's final outcome to go out.
REPORT_WAIT_S = 1.0


class Bridge(Stopping):
    def __init__(self, session: zenoh.Session, link: NaoqiLink, config: BridgeConfig) -> None:
        self.session, self.link, self.config = session, link, config
        self.reader = Reader(link, config.fall_tilt_deg)
        self.player = Player(
            link,
            replace(config.play, max_fraction=config.joint_speed_fraction),
            lambda: self._latest,
            self._watch,
            lambda ex: self._report(ex, False),
        )
        self.nonces = UsedNonces(config.nonces)
        self.outcomes = OutcomeBoard(session, config.robot, config.key, config.outbox)
        self.journal = Journal(config.journal)
        self.falls = FallLog(config.falls)
        self.latch = EstopLatch(config.latch)
        #: Whether the last reading was fallen (None before the first: a robot found
        #: lying at start is not a new fall).
        self._was_fallen: bool | None = None
        self._lock = threading.Lock()
        self.stopper = Stopper(self.player)
        self._closed = threading.Event()
        self._latest: Reading | None = None
        self._current: Execution | None = None
        self._player_thread: threading.Thread | None = None
        self.deadman = DeadMan(config.heartbeat_timeout_s)
        self._inbox = Inbox(session, "execute")
        self._posture_inbox = Inbox(session, "posture")
        self._posture_running = False
        self.posture = PostureDesk(
            link, config, self._admit_posture, self._end_posture, self._posture_stop
        )
        self._complain = Throttle(log.warning)
        self._estop = EstopKey(self.emergency_stop, self._complain)
        self._threads = [threading.Thread(target=self._state_loop, name="state", daemon=True)]
        self._declared: list = []

    # --- lifecycle -----------------------------------------------------------------------

    def start(self) -> None:
        s, name = self.session, {"robot": self.config.robot}
        self._state_pub = s.declare_publisher(
            ROBOT_STATE.build(**name), congestion_control=zenoh.CongestionControl.DROP, express=True
        )
        self._declared = [
            self._state_pub,
            s.declare_subscriber(ROBOT_ESTOP.build(**name), self._estop.on_sample),
            s.declare_queryable(ROBOT_ESTOP.build(**name), self._estop.on_query),
            s.declare_subscriber(ROBOT_HEARTBEAT.build(**name), self._on_heartbeat),
        ]
        self.outcomes.start()
        left = self.journal.leftover()
        if left is not None:
            log.warning("execution %s: %s", left.execution, left.reason)
            self.outcomes.publish(left.execution, left.encode(), final=True)
            self.journal.clear()
        self.stopper.start()
        for thread in self._threads:
            thread.start()
        self._inbox.add(ROBOT_EXECUTE.build(**name), self.handle_execute)
        self._inbox.add(ROBOT_RESET.build(**name), self.handle_reset)
        self._inbox.start()
        self._posture_inbox.add(ROBOT_POSTURE.build(**name), self.posture.handle)
        self._posture_inbox.start()
        self._declared.append(s.liveliness().declare_token(ROBOT_TOKEN.build(**name)))
        log.info("bridge for %s (%s) is up", self.config.robot, self.config.target)

    def close(self) -> None:
        with self._lock:
            ex, thread = self._current, self._player_thread
        if ex is not None:
            self._stop(ex, ExecutionState.ABORTED, "the bridge is shutting down")
        if thread is not None:
            thread.join(10)
        self._closed.set()
        self._inbox.close()
        self._posture_inbox.close()
        for thread in self._threads:
            if thread.is_alive():
                thread.join(5)
        self.stopper.close()
        for item in reversed(self._declared):
            item.undeclare()
        self.outcomes.close()

    # --- execute -------------------------------------------------------------------------

    def handle_execute(self, payload: bytes | None) -> tuple[bool, bytes]:
        """(accepted?, reply payload) for one execute query; never raises."""
        try:
            execution = self._admit(payload)
        except Refusal as refusal:
            log.warning("refused an execution (%s): %s", refusal.code, refusal.reason)
            return False, Refused(refusal.code, refusal.reason).encode()
        except Exception as exc:  # nothing has moved: say so and keep serving
            log.exception("execute failed")
            return False, Refused("internal", f"{type(exc).__name__}: {exc}").encode()
        reply = Accepted(
            execution.id,
            self.config.robot,
            execution.candidate,
            execution.speed,
            execution.duration_s,
        )
        return True, reply.encode()

    def _admit(self, payload: bytes | None) -> Execution:
        cfg = self.config
        try:
            request = ExecuteRequest.decode(payload)
        except MessageError as exc:
            raise Refusal("malformed", str(exc)) from None
        if request.target != cfg.target:
            raise Refusal(
                "target", f"this bridge drives the {cfg.target!r} robot, not {request.target!r}"
            )
        check_speed(request.speed, cfg.max_speed)
        motion_hash = request.motion.content_hash()
        try:
            verify(cfg.key, request.ticket, motion_hash, cfg.target, request.speed, cfg.robot)
        except TicketError as exc:
            raise Refusal("ticket", str(exc)) from None
        try:
            playback = request.ticket.playback
        except InputError as exc:
            raise Refusal("ticket", f"the ticket's playback: {exc}") from None
        check_playback(playback, cfg.max_episode_s)
        timeline = Timeline(request.motion, request.speed)
        check_velocity(timeline, cfg.joint_speed_fraction)
        confirm(self.session, cfg.key, request.ticket)
        self._let_last_report()
        with self._lock:
            self._check_ready()
            try:
                self.nonces.claim(request.ticket)
            except TicketError as exc:
                raise Refusal("ticket", str(exc)) from None
            ex = Execution(
                id=uuid.uuid4().hex[:12],
                robot=cfg.robot,
                candidate=request.ticket.candidate,
                motion_hash=motion_hash,
                target=cfg.target,
                speed=request.speed,
                timeline=timeline,
                duration_s=playback.motion_wall_s,
                settle_s=playback.settle_s,
                ticket=request.ticket.nonce,
            )
            self.journal.begin(ex)
            self._current = ex
            self._player_thread = threading.Thread(
                target=self._run, args=(ex,), name=f"play-{ex.id}", daemon=True
            )
            self._player_thread.start()
        log.info("executing %s (candidate %s) at speed %g", ex.id, ex.candidate, ex.speed)
        return ex

    def _check_free(self, what: str) -> Reading:
        """No execution, stop or posture command under way; NAOqi reachable (the reading
        checked is returned, so later checks judge the same one); an operator holding the
        dead-man; and no e-stop latched."""
        if self.latch.reason:
            raise Refusal(
                "estop",
                f"the e-stop is latched ({self.latch.reason}): reset it from a console first",
            )
        ex = self._current
        if ex is not None and self._busy():
            raise Refusal("busy", f"execution {ex.id} is still running")
        if self.stopper.pending:
            raise Refusal("busy", "the robot is being stopped")
        if self._posture_running:
            raise Refusal("busy", "a posture command is under way")
        reading = self._latest
        if not self.link.connected or reading is None:
            raise Refusal("disconnected", f"not connected to NAOqi at {self.link.url}")
        if not self.deadman.held():
            raise Refusal(
                "heartbeat",
                f"no operator heartbeat in the last {self.config.heartbeat_timeout_s:g} s: "
                f"the dead-man must be held to {what}",
            )
        return reading

    def _let_last_report(self) -> None:
        """An ended execution's final outcome is going out (a client may have seen it
        already, and act on it at once): let it, before judging the robot busy."""
        last = self._current
        if last is not None and last.finished:
            last.reported.wait(REPORT_WAIT_S)

    def _admit_posture(self, ticket: PostureTicket) -> None:
        """Admit a posture command whose ticket verified: the robot free, then the
        ticket used up before anything moves."""
        self._let_last_report()
        with self._lock:
            self._check_free("command a posture")
            try:
                self.nonces.claim(ticket)
            except TicketError as exc:
                raise Refusal("ticket", str(exc)) from None
            self._posture_running = True

    def _end_posture(self) -> None:
        with self._lock:
            self._posture_running = False

    def _check_ready(self) -> None:
        """The robot must be free, reachable, up, stiff, and watched by an operator."""
        cfg = self.config
        reading = self._check_free("execute")
        if reading.fallen:
            raise Refusal("robot", f"the robot is down (torso tilt {reading.tilt:.0f} deg)")
        weak = int(np.argmin(reading.stiffness))
        if reading.stiffness[weak] < cfg.min_stiffness:
            raise Refusal(
                "robot",
                f"{JOINT_NAMES[weak]} has stiffness {reading.stiffness[weak]:.2f}: "
                "wake the robot up first",
            )
        why = self._health(reading)
        if why:
            raise Refusal("health", why)

    def _health(self, reading: Reading) -> str:
        return health_refusal(self.config.health, reading.temperature, self.falls.last_hour())

    def _count_fall(self, reading: Reading) -> None:
        if reading.fallen and self._was_fallen is False:
            self.falls.add()
            log.warning("the robot fell (%d in the last hour)", self.falls.last_hour())
        self._was_fallen = reading.fallen

    def _run(self, ex: Execution) -> None:
        """The execution's thread: play it, stop the robot unless it transferred, wait
        for every stop under way, then report the final outcome."""
        self.player.run(ex)
        if ex.state != ExecutionState.TRANSFERRED:
            self.player.halt(ex.state == ExecutionState.ABORTED and self.config.play.relax_on_stop)
        self.stopper.wait_idle(timeout=5.0)
        self._report(ex, final=True)
        log.info("execution %s: %s %s", ex.id, ex.state, ex.reason)

    def _busy(self) -> bool:
        """An execution runs until its final outcome has gone out."""
        ex = self._current
        return ex is not None and not ex.reported.is_set()

    # --- state and outcomes ---------------------------------------------------------------

    def _state_loop(self) -> None:
        period = 1.0 / self.config.state_hz
        next_t, seq = time.monotonic(), 0
        while not self._closed.wait(max(0.0, next_t - time.monotonic())):
            reading = self._read()
            self._latest = reading
            if reading is not None:
                self._count_fall(reading)
            self.deadman.check()
            with self._lock:
                ex = self._current
            if ex is not None and not ex.finished:
                if reading is None:
                    self._stop(
                        ex, ExecutionState.ABORTED, f"lost the NAOqi link to {self.link.url}"
                    )
                else:
                    ex.record(
                        reading.time,
                        reading.joints,
                        reading.tilt,
                        reading.temperature,
                        reading.current,
                    )
                    if reading.fallen:
                        self._stop(
                            ex,
                            ExecutionState.FELL,
                            f"the robot fell (torso tilt {reading.tilt:.0f} deg)",
                        )
            self._state_pub.put(self._state(reading, ex, seq))
            seq += 1
            next_t += period
            if time.monotonic() - next_t > 0.1:
                next_t = time.monotonic()

    def _read(self) -> Reading | None:
        if not self.link.connected:
            return None
        try:
            return self.reader.read()
        except LinkDown:
            return None
        except NaoqiError as exc:
            self._complain("naoqi", f"state read failed: {exc}")
            return None

    def _state(self, reading: Reading | None, ex: Execution | None, seq: int) -> bytes:
        running = ex is not None and self._busy()
        health = self._health(reading) if reading is not None else ""
        age = self.deadman.age()
        return robot_state(
            self.config, reading, ex if running else None, seq, age, health,
            self.falls.last_hour(), self.latch.reason,
        ).encode()  # fmt: skip

    def _report(self, ex: Execution, final: bool) -> None:
        payload = ex.outcome(final).encode()
        if final:
            self.journal.finish(payload)
        self.outcomes.publish(ex.id, payload, final)
        if final:
            self.journal.clear()
            ex.reported.set()
