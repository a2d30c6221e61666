"""Finding 3: each bundle may do only what its role does, on only its own robot's keys.

A real ``dualsim-router`` over TLS on loopback, with the bundles ``dualsim-pki`` issues
(robots ``robot-a`` and ``robot-b``, operator ``alice``). Each attack is made with a
bundle that a machine holds (a worker PC's, robot A's laptop's) against a listener of
the identity the keys belong to; each is paired with the same message from the role
that may send it, so a test whose path is broken cannot pass. Zenoh delivers a
session's own messages to itself without the router, so every listener has a session
of its own.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

import pytest
import zenoh
from bundles import Bundles

from models.wire.keys import (
    ROBOT_ESTOP,
    ROBOT_EXECUTE,
    ROBOT_HEARTBEAT,
    ROBOT_OUTCOME,
    ROBOT_POSTURE,
    ROBOT_STATE,
    ROBOT_TOKEN,
    RUN_GATE,
)

NAMES = ("evolver", "worker", "bridge.robot-a", "bridge.robot-b", "console.alice")
#: After the allowed twin of an attack has arrived, how long a forged message that
#: slipped through is given to arrive too (the router forwards in well under 10 ms).
GRACE_S = 0.5


class Seen:
    """What a listener received, with a wait for the allowed messages."""

    def __init__(self) -> None:
        self.items: list[tuple[str, bytes]] = []
        self._cond = threading.Condition()

    def add(self, key: str, payload: bytes) -> None:
        with self._cond:
            self.items.append((key, payload))
            self._cond.notify_all()

    def sample(self, s: zenoh.Sample) -> None:
        self.add(str(s.key_expr), s.payload.to_bytes())

    def query(self, q: zenoh.Query) -> None:
        self.add(str(q.key_expr), q.payload.to_bytes() if q.payload else b"")
        q.reply(q.key_expr, b"answered by the rightful holder")
        q.drop()

    def until(self, predicate: Callable[[list[bytes]], bool], what: str) -> None:
        with self._cond:
            if not self._cond.wait_for(lambda: predicate([p for _, p in self.items]), 20):
                raise AssertionError(f"timed out waiting for {what}; seen {self.items}")

    def payloads(self) -> list[bytes]:
        with self._cond:
            return [p for _, p in self.items]


@pytest.fixture(params=["secure", "lab"])
def bus(request, tmp_path, endpoint, make_router) -> Iterator[Bundles]:
    tls = endpoint.replace("tcp/", "tls/")
    bundles = Bundles(tmp_path, tls, request.param)
    for name in (*NAMES, "router"):  # the router's last: it admits every bundle before it
        bundles.issue(name)
    make_router(tmp_path, tls).start()
    yield bundles


@pytest.fixture
def sessions(bus) -> Iterator[Callable[[str], zenoh.Session]]:
    opened: list[zenoh.Session] = []

    def open_(name: str) -> zenoh.Session:
        opened.append(bus.session(name))
        return opened[-1]

    yield open_
    for s in reversed(opened):
        s.close()


def ask(session: zenoh.Session, key: str, payload: bytes) -> list[bytes]:
    return [r.ok.payload.to_bytes() for r in session.get(key, payload=payload, timeout=2) if r.ok]


def declared(listener: Seen, probe: Callable[[bytes], object]) -> None:
    """Wait until the listener's declaration has reached the router: an allowed probe
    (sent again until one arrives) comes through."""
    deadline = time.monotonic() + 20
    while b"probe" not in listener.payloads():
        assert time.monotonic() < deadline, "the allowed probe never arrived"
        probe(b"probe")
        time.sleep(0.1)


def test_a_workers_bundle_cannot_approve_a_candidate(sessions):
    approvals = Seen()
    evolver = sessions("evolver")
    approve = RUN_GATE.build(run="r1", verb="approve")
    evolver.declare_queryable(approve, approvals.query)
    console, worker = sessions("console.alice"), sessions("worker")
    declared(approvals, lambda p: ask(console, approve, p))
    forged = ask(worker, approve, b"approve c1 for nao at 1.0, says the worker")
    assert ask(console, approve, b"approved by alice") == [b"answered by the rightful holder"]
    assert forged == []
    assert b"approve c1 for nao at 1.0, says the worker" not in approvals.payloads()


def test_a_workers_bundle_cannot_heartbeat_execute_or_pose(sessions):
    robot = {"robot": "robot-a"}
    bridge, seen = sessions("bridge.robot-a"), Seen()
    bridge.declare_subscriber(ROBOT_HEARTBEAT.build(**robot), seen.sample)
    bridge.declare_queryable(ROBOT_EXECUTE.build(**robot), seen.query)
    bridge.declare_queryable(ROBOT_POSTURE.build(**robot), seen.query)
    console, worker = sessions("console.alice"), sessions("worker")
    declared(seen, lambda p: console.put(ROBOT_HEARTBEAT.build(**robot), p))
    worker.put(ROBOT_HEARTBEAT.build(**robot), b"forged heartbeat")
    forged_execute = ask(worker, ROBOT_EXECUTE.build(**robot), b"forged execute")
    forged_posture = ask(worker, ROBOT_POSTURE.build(**robot), b"forged Crouch")
    console.put(ROBOT_HEARTBEAT.build(**robot), b"alice's heartbeat")
    assert ask(console, ROBOT_POSTURE.build(**robot), b"alice's Crouch")
    seen.until(lambda p: b"alice's heartbeat" in p and b"alice's Crouch" in p, "alice's")
    time.sleep(GRACE_S)
    assert forged_execute == [] and forged_posture == []
    assert not {b"forged heartbeat", b"forged execute", b"forged Crouch"} & set(seen.payloads())


def test_a_workers_bundle_cannot_suppress_or_forge_an_estop(sessions):
    robot = {"robot": "robot-a"}
    estop = ROBOT_ESTOP.build(**robot)
    bridge, at_bridge = sessions("bridge.robot-a"), Seen()
    bridge.declare_subscriber(estop, at_bridge.sample)
    bridge.declare_queryable(estop, at_bridge.query)
    worker, at_worker = sessions("worker"), Seen()
    for key in (estop, ROBOT_ESTOP.wildcard()):  # to swallow it, or to answer it first
        worker.declare_subscriber(key, at_worker.sample)
        worker.declare_queryable(key, at_worker.query)
    console = sessions("console.alice")
    declared(at_bridge, lambda p: console.put(estop, p))
    sessions("worker").put(estop, b"forged e-stop")  # the listening session would hear itself
    console.put(ROBOT_ESTOP.wildcard(), b"alice's e-stop")
    replies = ask(console, ROBOT_ESTOP.wildcard(), b"alice's e-stop query")
    at_bridge.until(lambda p: b"alice's e-stop" in p, "alice's e-stop at the bridge")
    time.sleep(GRACE_S)
    assert replies == [b"answered by the rightful holder"]  # the bridge's, and only its
    assert at_worker.payloads() == []
    assert b"forged e-stop" not in at_bridge.payloads()


def test_robot_as_bridge_cannot_touch_robot_bs_keys_nor_put_a_heartbeat(sessions):
    b = {"robot": "robot-b"}
    own = {"robot": "robot-a"}
    at_b, at_a, at_console = Seen(), Seen(), Seen()
    bridge_b = sessions("bridge.robot-b")
    bridge_b.declare_subscriber(ROBOT_HEARTBEAT.build(**b), at_b.sample)
    bridge_b.declare_subscriber(ROBOT_ESTOP.build(**b), at_b.sample)
    bridge_b.declare_queryable(ROBOT_EXECUTE.build(**b), at_b.query)
    listener_a = sessions("bridge.robot-a")  # robot A's own bridge, listening
    listener_a.declare_subscriber(ROBOT_HEARTBEAT.build(**own), at_a.sample)
    console = sessions("console.alice")
    console.declare_subscriber(ROBOT_STATE.build(**b), at_console.sample)
    console.declare_subscriber(ROBOT_OUTCOME.wildcard(**b), at_console.sample)
    tokens: list[str] = []
    console.liveliness().declare_subscriber(
        ROBOT_TOKEN.build(**b), lambda s: tokens.append(str(s.kind)), history=True
    )
    declared(at_b, lambda p: console.put(ROBOT_HEARTBEAT.build(**b), p))
    declared(at_a, lambda p: console.put(ROBOT_HEARTBEAT.build(**own), p))

    bridge_a, at_a_bridge = sessions("bridge.robot-a"), Seen()
    bridge_a.put(ROBOT_STATE.build(**b), b"forged state of B")
    bridge_a.put(ROBOT_OUTCOME.build(robot="robot-b", execution="e1"), b"forged outcome of B")
    bridge_a.put(ROBOT_HEARTBEAT.build(**b), b"forged heartbeat of B")
    bridge_a.put(ROBOT_HEARTBEAT.build(**own), b"forged heartbeat of A")
    bridge_a.put(ROBOT_ESTOP.build(**b), b"forged e-stop of B")
    bridge_a.liveliness().declare_token(ROBOT_TOKEN.build(**b))
    bridge_a.declare_subscriber(ROBOT_HEARTBEAT.build(**b), at_a_bridge.sample)
    bridge_a.declare_queryable(ROBOT_EXECUTE.build(**b), at_a_bridge.query)
    # Another session of A's: its own session would answer it from the local queryable.
    forged_execute = ask(
        sessions("bridge.robot-a"), ROBOT_EXECUTE.build(**b), b"forged execute on B"
    )

    bridge_b.put(ROBOT_STATE.build(**b), b"B's own state")
    console.put(ROBOT_HEARTBEAT.build(**b), b"alice's heartbeat for B")
    executes = ask(console, ROBOT_EXECUTE.build(**b), b"alice's execute on B")
    at_console.until(lambda p: b"B's own state" in p, "B's own state at the console")
    at_b.until(lambda p: b"alice's heartbeat for B" in p, "alice's heartbeat at B")
    time.sleep(GRACE_S)
    assert executes == [b"answered by the rightful holder"]  # B's bridge, not A's
    assert forged_execute == []
    assert at_console.payloads() == [b"B's own state"]
    assert tokens == []
    assert not [p for p in at_b.payloads() if p.startswith(b"forged")]
    assert b"forged heartbeat of A" not in at_a.payloads()
    assert at_a_bridge.payloads() == []
