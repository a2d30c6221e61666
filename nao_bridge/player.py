"""Plays one execution through ALMotion, never more than a few hundredths of a second
ahead.

The slowed timeline is streamed with ``setAngles``, NAOqi's reactive joint control:
every ``stream_every_s`` (ALMotion's 20-ms cycle) the pose ``lead_s`` ahead on the
timeline, at the one speed fraction that lets every joint get there in time. A newer
``setAngles`` replaces the target of the one before, so the robot never holds more
than ``lead_s`` of motion: if the bridge dies, it stops within that time, and a stop
is one ``killAll``. (Overlapping ``angleInterpolation`` chunks would not do: NAOqi
postpones a motion task whose joints another task has booked, "Motion task", case 1.)

If the robot is not at the timeline's start (StandInit) it first goes there with
ALRobotPosture at a low speed. After the motion the robot is watched for the
execution's ``settle_s`` (its ticket's) more before the execution counts as transferred.
On the mock, whose field puts the ball back and measures it, the ball is put on its spot
before the motion and its travel measured after the settle.

No joint is ever asked for more than the execution's speed fraction of its NAO limit
(nor more than the bridge's ``max_fraction``): not by the lead-in, and not when the
robot has fallen behind the timeline (a stalled bridge or link) and catches up. A
motion whose slowed timeline would need more plays its fastest stretches at that cap.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from models.robot.joints import JOINT_NAMES, MAX_VELOCITY, STAND_INIT
from models.vocab import ExecutionState
from nao_bridge.execution import Execution
from nao_bridge.naoqi import LinkDown, NaoqiError, NaoqiLink, Services
from nao_bridge.reader import Reading
from nao_bridge.safety import clamp

log = logging.getLogger("bridge")
NAMES = list(JOINT_NAMES)
#: The lowest speed fraction sent: a joint standing still needs none, NAOqi wants > 0.
MIN_FRACTION = 0.01
#: Joints get a speed this much above what the stream needs, so jitter leaves none behind.
SPEED_MARGIN = 1.25
LOOP_S = 0.01
REPORT_EVERY_S = 0.2
#: How long a stop waits for the calls already on their way before its last killAll (s).
IN_FLIGHT_S = 1.0


@dataclass(frozen=True)
class PlayConfig:
    lead_s: float = 0.04
    stream_every_s: float = 0.02
    #: The highest speed fraction a setAngles may carry (the bridge's joint speed cap).
    max_fraction: float = 1.0
    #: Joints further than this (rad) from StandInit get a lead-in with ALRobotPosture.
    start_tolerance: float = 0.1
    lead_in_speed: float = 0.2
    relax_on_stop: bool = False


class Player:
    def __init__(
        self,
        link: NaoqiLink,
        config: PlayConfig,
        latest: Callable[[], Reading | None],
        watch: Callable[[Execution], None],
        report: Callable[[Execution], None],
    ) -> None:
        """``latest`` gives the newest state reading, ``watch`` may finish the execution
        (the dead-man), ``report`` publishes its progress."""
        self.link = link
        self.config = config
        self.latest = latest
        self.watch = watch
        self.report = report
        self._feed_lock = threading.Lock()
        self._calls: list[Any] = []

    def run(self, ex: Execution) -> None:
        """Play ``ex`` until it is finished: transferred at its end, or by whatever ended
        it first (here a NAOqi failure; elsewhere an e-stop, the dead-man or a fall)."""
        try:
            self._prepare(ex)
            start = None if ex.finished else self._ball(place=True)
            if not ex.finished:
                self._play(ex)
            if not ex.finished:
                self._settle(ex)
            if start is not None:
                end = self._ball(place=False)
                ex.ball_m = None if end is None else end - start
        except LinkDown as exc:
            ex.finish(ExecutionState.ABORTED, str(exc))
        except NaoqiError as exc:
            ex.finish(ExecutionState.ABORTED, f"NAOqi refused a call: {exc}")
        except Exception as exc:  # a bridge bug must still stop the robot
            log.exception("execution %s failed", ex.id)
            ex.finish(ExecutionState.ABORTED, f"bridge error: {type(exc).__name__}: {exc}")

    def _ball(self, place: bool) -> float | None:
        """Where the ball is along x (m) on a robot with a field of its own (the mock's),
        put back on its spot first if ``place``; None on a NAO (its operator measures)."""

        def where(services: Services) -> float | None:
            if services.field is None:
                return None
            if place:
                services.field.placeBall()
            return float(services.field.ballPosition()[0])

        return self.link.call(where)

    def halt(self, relax: bool = False) -> None:
        """Stop every motion now: killAll (and stopMove, for a posture move), then again
        once every call sent has landed or ``IN_FLIGHT_S`` has passed (a setAngles still on
        its way when the first killAll lands would otherwise move the robot)."""
        with self._feed_lock:
            calls, self._calls = self._calls, []
            try:
                self._kill()
                deadline = time.monotonic() + IN_FLIGHT_S
                for c in calls:
                    left = deadline - time.monotonic()
                    if left > 0:
                        c.wait(int(left * 1000))
                self._kill()
                if relax:
                    self.link.call(lambda s: s.motion.setStiffnesses("Body", 0.0))
            except (LinkDown, NaoqiError) as exc:
                log.warning("could not stop the robot through NAOqi: %s", exc)
            except Exception:  # a stop must never end in a crash; say so loudly
                log.exception("stopping the robot failed")

    def _kill(self) -> None:
        self.link.call(lambda s: s.motion.killAll())
        self.link.call(lambda s: s.posture.stopMove())

    def _prepare(self, ex: Execution) -> None:
        reading = self.latest()
        if reading is None:
            raise LinkDown("no state reading from the robot yet")
        off = np.abs(reading.joints - STAND_INIT)
        if float(off.max()) <= self.config.start_tolerance:
            return
        log.info(
            "execution %s: %s is %.2f rad from StandInit; going there first",
            ex.id,
            JOINT_NAMES[int(off.argmax())],
            off.max(),
        )
        lead_in = min(self.config.lead_in_speed, self.cap(ex))
        with self._feed_lock:
            if ex.finished:
                return
            call = self.link.call(
                lambda s: s.posture.goToPosture("StandInit", lead_in, _async=True)
            )
            self._calls.append(call)
        while not ex.finished and not call.isFinished():
            self.watch(ex)
            ex.ended.wait(LOOP_S)
        if not ex.finished:
            self.link.check(call)
            if not call.value():
                raise NaoqiError("ALRobotPosture could not bring the robot to StandInit")

    def _play(self, ex: Execution) -> None:
        cfg = self.config
        ex.t0 = time.monotonic()
        next_send, next_report, sent_to = 0.0, 0.0, 0.0
        while not ex.finished:
            self.watch(ex)
            tau = time.monotonic() - ex.t0
            if sent_to < ex.duration_s and tau >= next_send:
                sent_to = self._send(ex, tau)
                next_send = tau + cfg.stream_every_s
            with self._feed_lock:
                self._check_landed()
                pending = list(self._calls)
            if tau >= ex.duration_s and sent_to >= ex.duration_s:
                for call in pending:
                    call.wait(int(IN_FLIGHT_S * 1000))
                with self._feed_lock:
                    self._check_landed()
                return
            if tau >= next_report:
                self.report(ex)
                next_report = tau + REPORT_EVERY_S
            ex.ended.wait(LOOP_S)

    def _send(self, ex: Execution, tau: float) -> float:
        """Send the pose ``lead_s`` ahead of ``tau`` with the speed fraction that takes the
        joints there from the pose at ``tau``; returns the timeline time sent."""
        with self._feed_lock:
            if ex.finished:
                return ex.duration_s
            ahead = min(tau + self.config.lead_s, ex.duration_s)
            now, target = clamp(ex.timeline.sample(np.array([tau, ahead])))
            travel = np.abs(target - now)
            reading = self.latest()
            if reading is not None:  # a robot behind the timeline catches up
                travel = np.maximum(travel, np.abs(target - reading.joints))
            span = max(ahead - tau, self.config.stream_every_s)
            need = float(np.max(travel / (span * MAX_VELOCITY)))
            fraction = min(max(SPEED_MARGIN * need, MIN_FRACTION), self.cap(ex))
            angles = target.tolist()
            call = self.link.call(
                lambda s: s.motion.setAngles(NAMES, angles, fraction, _async=True)
            )
            self._check_landed()
            self._calls.append(call)
        return ahead

    def cap(self, ex: Execution) -> float:
        """The highest speed fraction any command of ``ex`` may carry: its speed, within
        the bridge's joint speed cap."""
        return min(ex.speed, self.config.max_fraction)

    def _check_landed(self) -> None:
        """Raise on any call that landed with an error; keep those still on their way
        (``_feed_lock`` held)."""
        landed = [c for c in self._calls if c.isFinished()]
        self._calls = [c for c in self._calls if not c.isFinished()]
        for call in landed:
            self.link.check(call)

    def _settle(self, ex: Execution) -> None:
        """Keep watching (falls, the dead-man) for a while after the last knot."""
        until = time.monotonic() + ex.settle_s
        while not ex.finished and time.monotonic() < until:
            self.watch(ex)
            ex.ended.wait(LOOP_S)
        ex.finish(ExecutionState.TRANSFERRED)
