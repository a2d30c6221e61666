"""The console's one Zenoh session: subscriptions in, requests out, never on the UI thread.

Zenoh's callbacks only queue the raw payload; :meth:`Link.pump` (a Textual thread
worker) decodes and posts one message per event, coalescing the robots' 100 Hz
state to what a screen can show. Requests (status, gate verbs, execute, e-stop)
are blocking ``get`` calls made from thread workers, which return the message to
post. The operator heartbeat is published by :meth:`Link.beat` only while the UI
keeps petting it (and, where hold-to-run applies, while the operator holds the presence
key), so a frozen console or an absent operator stops the robot through the bridge's
dead-man.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from typing import TypedDict, TypeVar

import zenoh
from textual.message import Message

from models.errors import InputError
from models.gate.tickets import PostureTicket
from models.wire.candidates import GateReply, GateRequest
from models.wire.evaluation import decode_error
from models.wire.keys import (
    ROBOT_ESTOP,
    ROBOT_EXECUTE,
    ROBOT_OUTCOME,
    ROBOT_POSTURE,
    ROBOT_RESET,
    ROBOT_STATE,
    ROBOT_TOKEN,
    RUN_CANDIDATE,
    RUN_GATE,
    RUN_PROGRESS,
    RUN_STATUS,
    WORKER_TOKEN,
)
from models.wire.posture import (
    POSTURE_VERB,
    PostureDone,
    PostureRequest,
    PostureTicketRequest,
    decode_posture_ticket,
)
from models.wire.reset import EstopReset, ResetDone
from models.wire.robot_protocol import (
    Accepted,
    Estop,
    EstopAck,
    ExecuteRequest,
    Outcome,
    Refused,
)
from models.wire.telemetry import Status
from runtime.throttle import Throttle
from tui.events import decode
from tui.heartbeat import Heartbeats
from tui.messages import (
    CandidatesListed,
    EstopAnswered,
    ExecutionAnswered,
    GateAnswered,
    HoldNote,
    LinkNote,
    NoEvolver,
    OutcomeSeen,
    PostureAnswered,
    ResetAnswered,
    RobotStateSeen,
    StatusReply,
)
from tui.presence import PRESENCE_KEY, PRESENCE_WINDOW_S, Presence

#: Robot states reach the screen at most this often (each robot).
STATE_HZ = 10.0
REQUEST_TIMEOUT_S = 10.0
ESTOP_ACK_TIMEOUT_S = 1.0

Post = Callable[[Message], object]
T = TypeVar("T")


class _Urgent(TypedDict):
    """The e-stop's quality of service, for its put and its query alike."""

    priority: zenoh.Priority
    express: bool
    congestion_control: zenoh.CongestionControl


class Link:
    def __init__(
        self,
        config: zenoh.Config,
        post: Post,
        run: str = "",
        operator: str = "operator",
        hold_window_s: float = PRESENCE_WINDOW_S,
    ) -> None:
        self._config, self._post = config, post
        #: The run followed; fixed when given, else the most recent one that answers.
        self.run, self._pinned = run, bool(run)
        self.operator = operator
        self._inbox: queue.Queue[tuple[str, str, bytes]] = queue.Queue()
        self._closed = threading.Event()
        self._session: zenoh.Session | None = None
        self._declared: list = []
        self._estop_wanted = threading.Event()
        self._estop_reason = ""
        self._complain = Throttle(lambda text: self._post(LinkNote(text)))
        #: The operator heartbeat: ``heart.hold(robot)`` while the robot acts for us.
        self.heart = Heartbeats(operator, self._complain, self._let_go, Presence(hold_window_s))

    # --- lifecycle -------------------------------------------------------------------

    def open(self) -> None:
        s = self._session = self.heart.session = zenoh.open(self._config)

        def queue_sample(kind: str) -> Callable[[zenoh.Sample], None]:
            return lambda x: self._inbox.put((kind, str(x.key_expr), x.payload.to_bytes()))

        def queue_token(kind: str) -> Callable[[zenoh.Sample], None]:
            def on_token(x: zenoh.Sample) -> None:
                alive = b"1" if x.kind == zenoh.SampleKind.PUT else b""
                self._inbox.put((kind, str(x.key_expr), alive))

            return on_token

        self._declared = [
            s.declare_subscriber(RUN_PROGRESS.wildcard(), queue_sample("progress")),
            s.declare_subscriber(RUN_CANDIDATE.wildcard(), queue_sample("candidate")),
            s.declare_subscriber(ROBOT_STATE.wildcard(), queue_sample("state")),
            s.declare_subscriber(ROBOT_OUTCOME.wildcard(), queue_sample("outcome")),
            s.liveliness().declare_subscriber(
                WORKER_TOKEN.wildcard(), queue_token("worker"), history=True
            ),
            s.liveliness().declare_subscriber(
                ROBOT_TOKEN.wildcard(), queue_token("robot"), history=True
            ),
        ]

    def close(self) -> None:
        self._closed.set()
        for item in reversed(self._declared):
            item.undeclare()
        self._declared = []
        if self._session is not None:
            self._session.close()
            self._session = self.heart.session = None

    # --- events in (thread worker) -----------------------------------------------------

    def pump(self) -> None:
        """Decode what Zenoh delivered and post it, until closed."""
        pending: dict[str, bytes] = {}
        posted_at = 0.0
        while not self._closed.is_set():
            try:
                batch = [self._inbox.get(timeout=1 / STATE_HZ)]
            except queue.Empty:
                batch = []
            while True:
                try:
                    batch.append(self._inbox.get_nowait())
                except queue.Empty:
                    break
            for kind, key, payload in batch:
                if kind == "state":
                    pending[key] = payload
                else:
                    self._handle(kind, key, payload)
            if pending and time.monotonic() - posted_at >= 1 / STATE_HZ:
                for key, payload in pending.items():
                    self._handle("state", key, payload)
                pending.clear()
                posted_at = time.monotonic()

    def _handle(self, kind: str, key: str, payload: bytes) -> None:
        try:
            message = decode(kind, key, payload, self.run)
        except InputError as exc:
            self._complain(f"{kind}:{key}", f"ignored a malformed {kind} on {key}: {exc}")
            return
        if isinstance(message, RobotStateSeen):
            self.heart.saw(message.state.robot, message.state.heartbeat_age)
        if message is not None:
            self._post(message)

    # --- polling (thread worker) ---------------------------------------------------------

    def poll(self, every_s: float = 2.0) -> None:
        """Ask for the status now and every ``every_s``; list the gate and the robots'
        outcomes whenever a run is found or comes back, so a late start catches up."""
        listed = ""
        while not self._closed.is_set():
            statuses = self.status()
            if not statuses:
                self._post(NoEvolver())
                listed = ""
            for status in statuses:
                self._post(StatusReply(status))
            if self.run and self.run != listed:
                self._post_listing()
                listed = self.run
            self._closed.wait(every_s)

    def status(self) -> list[Status]:
        """The followed run's status (switching to the newest run if it went quiet)."""
        key = RUN_STATUS.build(run=self.run) if self._pinned else RUN_STATUS.wildcard()
        found: list[Status] = []
        for body in self._ask(key, None):
            try:
                found.append(Status.decode(body))
            except InputError as exc:
                self._complain("status", f"ignored a malformed status reply: {exc}")
        if not found:
            return []
        mine = [s for s in found if s.run == self.run]
        if not mine:
            newest = max(found, key=lambda s: s.history[-1].time if s.history else 0.0)
            self.run, mine = newest.run, [newest]
        return mine

    def _post_listing(self) -> None:
        answer = self.gate(GateRequest("list"))
        if answer.ok:
            self._post(CandidatesListed(list(answer.reply.candidates or ())))
        else:
            self._post(LinkNote(f"gate list refused: {answer.reason}"))
        for body in self._ask(ROBOT_OUTCOME.wildcard(), None):
            try:
                self._post(OutcomeSeen(Outcome.decode(body)))
            except InputError as exc:
                self._complain("outcome-query", f"ignored a malformed outcome reply: {exc}")

    def _ask(self, key: str, payload: bytes | None) -> list[bytes]:
        """Every ok reply's payload to a query on ``key`` (errors are logged)."""
        if self._session is None:
            return []
        out = []
        try:
            replies = self._session.get(
                key, payload=payload, target=zenoh.QueryTarget.ALL, timeout=REQUEST_TIMEOUT_S
            )
            for reply in replies:
                if reply.ok is not None:
                    out.append(reply.ok.payload.to_bytes())
        except zenoh.ZError as exc:
            self._complain(key, f"query on {key} failed: {exc}")
        return out

    # --- requests (thread workers) -------------------------------------------------------

    def gate(self, request: GateRequest) -> GateAnswered:
        def refused(reason: str) -> GateAnswered:
            return GateAnswered(request.verb, request.candidate, False, GateReply(), reason)

        if not self.run or self._session is None:
            return refused("no evolver found")
        key = RUN_GATE.build(run=self.run, verb=request.verb)
        try:
            replies = list(
                self._session.get(key, payload=request.encode(), timeout=REQUEST_TIMEOUT_S)
            )
        except zenoh.ZError as exc:
            return refused(f"query failed: {exc}")
        for reply in replies:
            if reply.ok is not None:
                try:
                    body = GateReply.decode(reply.ok.payload.to_bytes())
                except InputError as exc:
                    return refused(str(exc))
                return GateAnswered(request.verb, request.candidate, True, body, "")
            return refused(decode_error(reply.result.payload.to_bytes()))
        return refused(f"no evolver answered on {key} in {REQUEST_TIMEOUT_S:g} s")

    def execute(self, robot: str, request: ExecuteRequest) -> ExecutionAnswered:
        candidate = request.ticket.candidate
        key = ROBOT_EXECUTE.build(robot=robot)
        answer = self._ask_robot(key, request.encode(), Accepted.decode, REQUEST_TIMEOUT_S)
        return ExecutionAnswered(robot, candidate, *answer)

    def posture_ticket(self, request: PostureTicketRequest) -> tuple[PostureTicket | None, str]:
        """(the evolver's ticket for a posture command, "") or (None, why there is none)."""
        return self.ask_gate(POSTURE_VERB, request.encode(), decode_posture_ticket)

    def ask_gate(
        self, verb: str, payload: bytes, decode: Callable[[bytes], T]
    ) -> tuple[T | None, str]:
        """(the evolver's decoded answer to gate ``verb``, "") or (None, why there is none)."""
        if not self.run or self._session is None:
            return None, f"no evolver found to answer {verb}"
        key = RUN_GATE.build(run=self.run, verb=verb)
        try:
            for reply in self._session.get(key, payload=payload, timeout=REQUEST_TIMEOUT_S):
                if reply.ok is not None:
                    return decode(reply.ok.payload.to_bytes()), ""
                return None, decode_error(reply.result.payload.to_bytes())
        except (zenoh.ZError, InputError) as exc:
            return None, str(exc)
        return None, f"no evolver answered on {key} in {REQUEST_TIMEOUT_S:g} s"

    def reset(self, robot: str) -> ResetAnswered:
        """Release a robot's latched e-stop (it moves nothing)."""
        key = ROBOT_RESET.build(robot=robot)
        payload = EstopReset(self.operator).encode()
        return ResetAnswered(robot, *self._ask_robot(key, payload, ResetDone.decode, 10.0))

    def posture(self, robot: str, request: PostureRequest) -> PostureAnswered:
        """A posture command; the bridge answers once the robot has done it."""
        key = ROBOT_POSTURE.build(robot=robot)
        return PostureAnswered(robot, *self._ask_robot(key, request.encode(), PostureDone.decode))

    def _ask_robot(
        self, key: str, payload: bytes, decode: Callable[[bytes], T], timeout: float = 60.0
    ) -> tuple[T | None, str, str]:
        """(the decoded reply, "", "") or (None, refusal code, reason)."""
        if self._session is None:
            return None, "console", "no Zenoh session"
        try:
            replies = list(self._session.get(key, payload=payload, timeout=timeout))
        except zenoh.ZError as exc:
            return None, "console", f"query failed: {exc}"
        for reply in replies:
            try:
                if reply.ok is not None:
                    return decode(reply.ok.payload.to_bytes()), "", ""
                refused = Refused.decode(reply.result.payload.to_bytes())
                return None, refused.code, refused.reason
            except InputError as exc:
                return None, "console", str(exc)
        return None, "console", f"no bridge answered on {key} in {timeout:g} s"

    def trigger_estop(self, reason: str) -> None:
        """From the UI thread: :meth:`stopper` sends the e-stop at once."""
        self._estop_reason = reason
        self._estop_wanted.set()

    def stopper(self) -> None:
        """Send each triggered e-stop and post its acknowledgements (thread worker)."""
        while not self._closed.is_set():
            if self._estop_wanted.wait(0.1):
                self._estop_wanted.clear()
                self._post(self.estop(self._estop_reason))

    def estop(self, reason: str) -> EstopAnswered:
        """Stop every robot: an express put at top priority, then a query for the acks."""
        started = time.perf_counter()
        if self._session is None:
            return EstopAnswered([], 0.0)
        payload = Estop(self.operator, reason).encode()
        urgent: _Urgent = {
            "priority": zenoh.Priority.REAL_TIME,
            "express": True,
            "congestion_control": zenoh.CongestionControl.BLOCK,
        }
        acks = []
        try:
            self._session.put(ROBOT_ESTOP.wildcard(), payload, **urgent)
            replies = self._session.get(
                ROBOT_ESTOP.wildcard(),
                payload=payload,
                target=zenoh.QueryTarget.ALL,
                timeout=ESTOP_ACK_TIMEOUT_S,
                **urgent,
            )
            for reply in replies:
                if reply.ok is not None:
                    acks.append(EstopAck.decode(reply.ok.payload.to_bytes()))
        except (zenoh.ZError, InputError) as exc:
            self._complain("estop", f"e-stop: {exc}")
        return EstopAnswered(acks, time.perf_counter() - started)

    def _let_go(self, robot: str) -> None:
        self._post(
            HoldNote(
                f"{PRESENCE_KEY} let go: the heartbeat to {robot} stopped, its bridge stops "
                "the robot (start the motion again to go on)",
                "error",
            )
        )

    def beat(self) -> None:
        """Publish the operator heartbeat while held, until closed (thread worker)."""
        self.heart.run(self._closed)
