"""The operator's heartbeat, the console's half of the bridge's dead-man: sent only while
an execution or a posture command is held for a robot and the UI keeps petting it, so a
frozen console stops the robot."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import zenoh

from models.wire.keys import ROBOT_HEARTBEAT
from models.wire.robot_protocol import Heartbeat

HEARTBEAT_PERIOD_S = 0.1
#: The heartbeat stops when the UI has not petted it for this long.
UI_SILENCE_S = 0.5
#: A robot state whose heartbeat age is below this shows the bridge hears us.
FRESH_BEAT_S = 0.5
#: How long to wait for the bridge to show it hears us before asking it to act.
HEARTBEAT_WAIT_S = 3.0


class Heartbeats:
    def __init__(self, operator: str, complain: Callable[[str, str], None]) -> None:
        self.operator, self._complain = operator, complain
        self.session: zenoh.Session | None = None
        self._robot = ""
        self._petted = 0.0
        #: When each robot's state last showed a fresh heartbeat (monotonic s).
        self._seen: dict[str, float] = {}
        self._cond = threading.Condition()

    def hold(self, robot: str) -> None:
        """Start the heartbeat for ``robot`` and send the first beat now."""
        self._robot = robot
        self.pet()
        self._send(robot, 0)

    def release(self) -> None:
        self._robot = ""

    @property
    def holding(self) -> str:
        return self._robot

    def pet(self) -> None:
        """Called by a UI timer: the console's event loop is alive."""
        self._petted = time.monotonic()

    def saw(self, robot: str, heartbeat_age: float) -> None:
        """A state of ``robot`` arrived, carrying the age of the last beat it heard."""
        if 0.0 <= heartbeat_age < FRESH_BEAT_S:
            with self._cond:
                self._seen[robot] = time.monotonic()
                self._cond.notify_all()

    def await_fresh(self, robot: str, since: float, timeout: float) -> bool:
        """Wait until ``robot``'s state shows a fresh heartbeat received after ``since``
        (monotonic): the bridge refuses to act without one."""
        with self._cond:
            return self._cond.wait_for(lambda: self._seen.get(robot, -1.0) > since, timeout)

    def run(self, closed: threading.Event) -> None:
        """Publish the heartbeat while held and petted, until ``closed`` (a thread)."""
        seq = 1
        while not closed.wait(HEARTBEAT_PERIOD_S):
            robot = self._robot
            if robot and time.monotonic() - self._petted < UI_SILENCE_S:
                self._send(robot, seq)
                seq += 1

    def _send(self, robot: str, seq: int) -> None:
        if self.session is None:
            return
        try:
            self.session.put(
                ROBOT_HEARTBEAT.build(robot=robot),
                Heartbeat(self.operator, seq).encode(),
                express=True,
                priority=zenoh.Priority.INTERACTIVE_HIGH,
            )
        except zenoh.ZError as exc:
            self._complain("heartbeat", f"heartbeat: {exc}")
