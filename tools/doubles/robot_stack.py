"""A whole robot stack on one machine, for the benchmark and the tests: a mock robot
(in this process, so its physics can be read as ground truth, or as its own process, so
it can be killed), a real ``dualsim-bridge`` process on it, and a Zenoh session that
talks to the bridge as the operator console would, dead-man heartbeat included.

The stack also stands in for the evolver its bridge asks about tickets and tells its
outcomes (:class:`tools.doubles.stand_in_evolver.StandInEvolver`).
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import qi
import zenoh

from models.gate.tickets import PostureTicket, Ticket
from models.motion.keyframes import Motion
from models.motion.speed import SETTLE_S
from models.robot.joints import JOINT_NAMES
from models.task.reality import reality
from models.vocab import Target
from models.wire.codec import MessageError
from models.wire.keys import (
    ROBOT_ESTOP,
    ROBOT_EXECUTE,
    ROBOT_HEARTBEAT,
    ROBOT_OUTCOME,
    ROBOT_POSTURE,
    ROBOT_RESET,
    ROBOT_STATE,
    ROBOT_TOKEN,
)
from models.wire.posture import PostureDone, PostureRequest
from models.wire.reset import EstopReset, ResetDone
from models.wire.robot_protocol import (
    Accepted,
    Estop,
    ExecuteRequest,
    Heartbeat,
    Outcome,
    Refused,
    RobotState,
)
from runtime.zenoh_cli import free_port
from sims.mock_robot.server import MockRobot
from tools.doubles.stand_in_evolver import StandInEvolver

HEARTBEAT_S = 0.1


def wait_for(predicate: Callable[[], Any], what: str, timeout: float = 20.0) -> Any:
    """Poll ``predicate`` until it returns something truthy (for conditions no event
    reports, such as a process accepting connections)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")


class RobotStack:
    def __init__(
        self,
        workdir: Path,
        robot: str = "mock1",
        bridge_args: tuple[str, ...] = (),
        mock_process: bool = False,
        zenoh_configs: tuple[Path, Path, Path] | None = None,
        episode_s: float = 5.0,
        settle_s: float = SETTLE_S,
        acknowledge: bool = True,
        as_nao: bool = False,
    ) -> None:
        """``zenoh_configs``: (console, bridge, evolver) Zenoh config files of a deployment,
        for this process, the bridge and the stand-in evolver; by default the bridge
        connects to a peer here. ``episode_s``, ``settle_s``: the playback its tickets
        name (the gate's, by default). ``acknowledge``: tell the bridge, as the evolver
        does, that each final outcome is stored (else it keeps them and sends them again).
        ``as_nao``: the mock robot answers as a NAO does (for a ``--target nao`` bridge)."""
        self.workdir, self.robot, self.bridge_args = workdir, robot, bridge_args
        self.evolver = StandInEvolver(workdir / "ticket.key", robot, episode_s, settle_s)
        self.key_file, self.key = self.evolver.key_file, self.evolver.key
        self.acknowledge = acknowledge
        self.as_nao = as_nao
        self.zenoh_configs = zenoh_configs
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.mock: MockRobot | None = None
        self.mock_proc: subprocess.Popen | None = None
        self.bridge: subprocess.Popen | None = None
        self.bridge_log: list[str] = []
        self._cond = threading.Condition()
        self.state: RobotState | None = None
        self.state_times: list[float] = []
        self.outcomes: dict[str, list[Outcome]] = {}
        self.alive = False
        self._beating = threading.Event()
        self._closed = threading.Event()
        if mock_process:
            self.naoqi_url = f"tcp://127.0.0.1:{free_port()}"
            self.start_mock_process()
        else:
            self.mock = MockRobot(reality(), "tcp://127.0.0.1:0", as_nao=as_nao)
            self.naoqi_url = self.mock.url
        if zenoh_configs is not None:
            config = zenoh.Config.from_file(str(zenoh_configs[0]))
        else:
            config = zenoh.Config()
            config.insert_json5("mode", '"peer"')
            config.insert_json5("scouting/multicast/enabled", "false")
            config.insert_json5("listen/endpoints", json.dumps([self.endpoint]))
        self.session = zenoh.open(config)
        self._desk = (
            zenoh.open(zenoh.Config.from_file(str(zenoh_configs[2])))
            if zenoh_configs is not None
            else self.session
        )
        self._subs: list[zenoh.Subscriber | zenoh.Queryable] = [
            self.evolver.serve(self._desk),
            self.session.declare_subscriber(ROBOT_STATE.build(robot=robot), self._on_state),
            self.session.declare_subscriber(ROBOT_OUTCOME.wildcard(robot=robot), self._on_outcome),
            self.session.liveliness().declare_subscriber(
                ROBOT_TOKEN.build(robot=robot), self._on_token, history=True
            ),
        ]
        self._qi = qi.Session()
        self._heart = threading.Thread(target=self._heartbeat, daemon=True)
        self._heart.start()
        self.start_bridge()

    # --- processes -----------------------------------------------------------------------

    def start_bridge(self) -> None:
        cmd = [sys.executable, "-m", "nao_bridge.cli", "--naoqi", self.naoqi_url]
        cmd += ["--robot", self.robot, "--target", "mock", "--ticket-key", str(self.key_file)]
        if self.zenoh_configs is not None:
            cmd += ["-c", str(self.zenoh_configs[1]), *self.bridge_args]
        else:
            cmd += ["-e", self.endpoint, *self.bridge_args]
        self.bridge = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
        threading.Thread(target=self._relay, args=(self.bridge,), daemon=True).start()
        self.wait(lambda: self.alive and self.state is not None and self.state.connected, "bridge")

    def _relay(self, proc: subprocess.Popen[str]) -> None:
        """The bridge's log: kept in ``bridge_log`` and passed on to this stderr."""
        assert proc.stderr is not None  # started with stderr=PIPE
        for line in proc.stderr:
            self.bridge_log.append(line)
            sys.stderr.write(line)

    def kill_bridge(self) -> None:
        """SIGKILL: the bridge gets no chance to stop the robot."""
        if self.bridge is not None:
            self.bridge.kill()
            self.bridge.wait()
        self.wait(lambda: not self.alive, "the bridge's token to go")
        with self._cond:
            self.state = None

    def start_mock_process(self) -> None:
        cmd = [sys.executable, "-m", "sims.mock_robot.cli", "--naoqi", self.naoqi_url]
        cmd += ["--as-nao"] if self.as_nao else []
        self.mock_proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
        wait_for(self._reachable, "the mock robot to listen")

    def kill_mock_process(self) -> None:
        if self.mock_proc is not None:
            self.mock_proc.kill()
            self.mock_proc.wait()

    def _reachable(self) -> bool:
        probe = qi.Session()
        try:
            probe.connect(self.naoqi_url)
            probe.service("ALRobotPosture")  # the last one registered
            return True
        except RuntimeError:
            return False
        finally:
            probe.close()

    def close(self) -> None:
        self._closed.set()
        self._heart.join(2)
        for proc in (self.bridge, self.mock_proc):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(10)
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
        for sub in self._subs:
            sub.undeclare()
        if self._desk is not self.session:
            self._desk.close()
        self.session.close()
        self._qi.close()
        if self.mock is not None:
            self.mock.close()

    def __enter__(self) -> RobotStack:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the robot through NAOqi -----------------------------------------------------------

    def naoqi(self, service: str) -> Any:
        """A service of the mock robot, through qi (reconnecting if it was restarted)."""
        if not self._qi.isConnected():
            self._qi.close()
            self._qi = qi.Session()
            self._qi.connect(self.naoqi_url)
        return self._qi.service(service)

    def motion_commands(self) -> int:
        """How many motion commands the mock robot has received (its own ALMemory key)."""
        return int(self.naoqi("ALMemory").getData("Dualsim/MotionCommands"))

    def commanded(self) -> np.ndarray:
        return np.array(self.naoqi("ALMotion").getAngles(list(JOINT_NAMES), False))

    def reset_robot(self) -> None:
        """Back to StandInit, standing, stiff, the bridge idle and its e-stop reset."""
        self.wait_state(lambda s: not s.busy, "the bridge to idle")
        self.reset_estop()
        if self.mock is not None:
            self.mock.world.reset()
        else:
            self.naoqi("ALRobotPosture").goToPosture("StandInit", 1.0)
        self.wait_state(lambda s: not s.fallen, "the robot to stand")

    # --- talking to the bridge -------------------------------------------------------------

    def ticket(self, motion: Motion, speed: float, **override: Any) -> Ticket:
        """A ticket for ``motion`` on this robot (:meth:`StandInEvolver.ticket`)."""
        return self.evolver.ticket(motion, speed, **override)

    def revoke(self, ticket: Ticket, why: str) -> None:
        """Take a ticket back, as the evolver does on a rejection or a fall."""
        self.evolver.revoke(ticket, why)

    def ask(self, key: str, payload: bytes, timeout: float = 10.0) -> tuple[bool, bytes]:
        replies = list(self.session.get(key, payload=payload, timeout=timeout))
        if len(replies) != 1:
            raise AssertionError(f"{len(replies)} replies from {key}")
        reply = replies[0]
        if reply.ok is not None:
            return True, reply.ok.payload.to_bytes()
        return False, reply.result.payload.to_bytes()

    def execute_raw(self, payload: bytes) -> Accepted | Refused:
        ok, reply = self.ask(ROBOT_EXECUTE.build(robot=self.robot), payload)
        return Accepted.decode(reply) if ok else Refused.decode(reply)

    def execute(
        self, motion: Motion, speed: float, ticket: Ticket | None = None, target: str = Target.MOCK
    ) -> Accepted | Refused:
        ticket = ticket or self.ticket(motion, speed)
        return self.execute_raw(ExecuteRequest(motion, ticket, target, speed).encode())

    def posture_ticket(self, request: PostureRequest, **override: Any) -> PostureTicket:
        """A posture ticket for ``request`` on this robot."""
        return self.evolver.posture_ticket(request, **override)

    def posture(self, request: PostureRequest, timeout: float = 30.0) -> PostureDone | Refused:
        """A posture command, with a ticket for it unless the request carries one."""
        if request.ticket is None:
            request = replace(request, ticket=self.posture_ticket(request))
        ok, reply = self.ask(ROBOT_POSTURE.build(robot=self.robot), request.encode(), timeout)
        return PostureDone.decode(reply) if ok else Refused.decode(reply)

    def reset_estop(self) -> ResetDone:
        """A console's reset of the latched e-stop."""
        ok, reply = self.ask(ROBOT_RESET.build(robot=self.robot), EstopReset("harness").encode())
        if not ok:
            raise AssertionError(f"the reset was refused: {Refused.decode(reply)}")
        return ResetDone.decode(reply)

    def estop(self, reason: str = "test") -> None:
        """The console's e-stop: an express put at top priority."""
        self.session.put(
            ROBOT_ESTOP.build(robot=self.robot),
            Estop("harness", reason).encode(),
            priority=zenoh.Priority.REAL_TIME,
            express=True,
        )

    def heartbeats(self, on: bool) -> None:
        """Hold the dead-man (``on``: until the bridge has seen a beat) or let go."""
        if not on:
            self._beating.clear()
            return
        self._beating.set()
        self.session.put(ROBOT_HEARTBEAT.build(robot=self.robot), Heartbeat("harness", 0).encode())
        self.wait(
            lambda: self.state is not None and 0 <= self.state.heartbeat_age < 2 * HEARTBEAT_S,
            "the bridge to see the heartbeat",
        )

    def final_outcome(self, execution: str, timeout: float = 30.0) -> Outcome:
        def final() -> Outcome | None:
            done = [o for o in self.outcomes.get(execution, []) if o.final]
            return done[-1] if done else None

        return self.wait(final, f"the outcome of {execution}", timeout)

    def wait_running(self, execution: str, progress: float = 0.0) -> RobotState:
        """Wait until ``execution`` has played ``progress`` of its motion; if it ends
        first, say how it ended."""

        def ready() -> RobotState | None:
            done = [o for o in self.outcomes.get(execution, []) if o.final]
            if done:
                raise AssertionError(f"{execution} ended first: {done[-1].state} {done[-1].reason}")
            s = self.state
            ok = s is not None and s.execution == execution and s.progress >= progress
            return s if ok else None

        return self.wait(ready, f"{execution} to play {progress:.0%} of its motion")

    def wait_state(self, predicate: Callable[[RobotState], Any], what: str) -> RobotState:
        """Wait for a state published after this call that satisfies ``predicate``."""
        seq = self.state.seq if self.state is not None else -1
        return self.wait(
            lambda: self.state is not None and self.state.seq > seq and predicate(self.state),
            what,
        )

    def wait(self, predicate: Callable[[], Any], what: str, timeout: float = 30.0) -> Any:
        """Wait on the subscriptions' events until ``predicate`` holds."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                value = predicate()
                if value:
                    return value
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
                self._cond.wait(min(left, 0.1))

    # --- subscriptions ---------------------------------------------------------------------

    def _on_state(self, sample: zenoh.Sample) -> None:
        try:
            state = RobotState.decode(sample.payload.to_bytes())
        except MessageError:
            return
        with self._cond:
            self.state = state
            self.state_times.append(time.monotonic())
            del self.state_times[:-2000]
            self._cond.notify_all()

    def _on_outcome(self, sample: zenoh.Sample) -> None:
        try:
            outcome = Outcome.decode(sample.payload.to_bytes())
        except MessageError:
            return
        if outcome.final and self.acknowledge:
            self.evolver.acknowledge(self.session, outcome)
        with self._cond:
            self.outcomes.setdefault(outcome.execution, []).append(outcome)
            self._cond.notify_all()

    def _on_token(self, sample: zenoh.Sample) -> None:
        with self._cond:
            self.alive = sample.kind == zenoh.SampleKind.PUT
            self._cond.notify_all()

    def _heartbeat(self) -> None:
        key, seq = ROBOT_HEARTBEAT.build(robot=self.robot), 0
        while not self._closed.wait(HEARTBEAT_S):
            if self._beating.is_set():
                self.session.put(key, Heartbeat("harness", seq).encode())
                seq += 1
