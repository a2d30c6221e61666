"""The operator's heartbeat, the console's half of the bridge's dead-man: sent only while
an execution or a posture command is held for a robot and the UI keeps petting it, so a
frozen console stops the robot; on a target that needs a person (:mod:`tui.presence`),
only while the operator holds the presence key too, and a hold that lapses is let go."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import zenoh

from models.wire.keys import ROBOT_HEARTBEAT
from models.wire.robot_protocol import Heartbeat
from tui.presence import Presence

HEARTBEAT_PERIOD_S = 0.1
#: The heartbeat stops when the UI has not petted it for this long.
UI_SILENCE_S = 0.5
#: A robot state whose heartbeat age is below this shows the bridge hears us.
FRESH_BEAT_S = 0.5
#: How long to wait for the bridge to show it hears us before asking it to act.
HEARTBEAT_WAIT_S = 3.0


class Heartbeats:
    def __init__(
        self,
        operator: str,
        complain: Callable[[str, str], None],
        lapsed: Callable[[str], None] = lambda robot: None,
        presence: Presence | None = None,
    ) -> None:
        """``lapsed(robot)`` is called (from the heartbeat's thread) when the operator lets
        go of the presence key during a hold that needs it."""
        self.operator, self._complain, self._lapsed = operator, complain, lapsed
        self.session: zenoh.Session | None = None
        self.presence = presence or Presence()
        self._robot = ""
        #: This hold needs a person (hold-to-run), and one has held the key during it.
        self._needs = self._enabled = False
        self._petted = 0.0
        self._lock = threading.Lock()
        #: When each robot's state last showed a fresh heartbeat (monotonic s).
        self._seen: dict[str, float] = {}
        self._cond = threading.Condition()

    def hold(self, robot: str, presence: bool = False) -> None:
        """Start the heartbeat for ``robot`` and send the first beat now; with
        ``presence``, only while the operator holds the presence key."""
        with self._lock:
            self._robot, self._needs, self._enabled = robot, presence, False
        self.pet()
        if self.due() == robot:
            self._send(robot, 0)

    def release(self) -> None:
        with self._lock:
            self._robot = ""

    @property
    def holding(self) -> str:
        return self._robot

    @property
    def needs_presence(self) -> bool:
        """The current hold goes on only while a person holds the presence key."""
        return bool(self._robot) and self._needs

    @property
    def waiting(self) -> bool:
        """Held for a robot that needs a person, and nobody has held the key yet."""
        return self.needs_presence and not self._enabled

    def await_presence(self, robot: str, timeout: float) -> bool:
        """Wait (a thread) until the operator holds the presence key; False if nobody did
        within ``timeout`` or the hold was let go meanwhile (an e-stop, say)."""
        deadline = time.monotonic() + timeout
        while self._robot == robot:
            if self.presence.wait(min(0.1, max(0.0, deadline - time.monotonic()))):
                return self._robot == robot
            if time.monotonic() >= deadline:
                return False
        return False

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
            robot = self.due()
            if robot:
                self._send(robot, seq)
                seq += 1

    def due(self) -> str:
        """The robot a beat is due for now ("" none): held, the UI alive, and (if the hold
        needs it) a person present; a hold whose person let go is released for good."""
        with self._lock:
            robot = self._robot
            if not robot or time.monotonic() - self._petted >= UI_SILENCE_S:
                return ""
            if not self._needs:
                return robot
            if self.presence.present():
                self._enabled = True
                return robot
            lapsed = self._enabled
            if lapsed:
                self._robot = ""
        if lapsed:
            self._lapsed(robot)
        return ""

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
