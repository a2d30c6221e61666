"""Fuzzing every key: random and adversarial payloads sent over real Zenoh on loopback to
every queryable and subscriber of every role, which must stay up and answer with errors.

Targets: a real ``dualsim-worker`` (eval); the evolver's pool, through the replies of
a worker that lies; a real ``dualsim-evolver run --serve`` (status, the four gate verbs,
the outcome subscriber), whose store must pass ``PRAGMA integrity_check`` afterwards; a
real ``dualsim-bridge`` on an in-process mock robot (execute, estop put and query,
heartbeat, outcome query), which must not have moved the robot. Payloads: raw bytes, random MessagePack, and near-valid messages built
from the real message classes and then mutated (wrong types, NaN/inf, huge numbers and
lists, nested garbage, missing and unknown fields, wrong ``v`` or ``kind``, truncated),
motions with out-of-range angles, and tickets that are forged, expired or altered.
"""

from __future__ import annotations

import copy
import json
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
import pytest
import zenoh
from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

from evolver.pool.scheduler import PoolError, WorkerPool
from models.errors import InputError
from models.gate.tickets import sign
from models.motion import genome
from models.motion.keyframes import sample_kick
from models.motion.speed import Playback
from models.robot.joints import N_JOINTS
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.vocab import EXECUTION_STATES
from models.wire.candidates import GATE_VERBS, GateReply, GateRequest
from models.wire.codec import MAX_PAYLOAD
from models.wire.evaluation import EvalItem, EvalReply, EvalRequest, decode_error
from models.wire.keys import (
    ROBOT_ESTOP,
    ROBOT_EXECUTE,
    ROBOT_HEARTBEAT,
    ROBOT_OUTCOME,
    ROBOT_STATE,
    RUN_GATE,
    RUN_STATUS,
    WORKER_EVAL,
    WORKER_TOKEN,
)
from models.wire.robot_protocol import (
    EstopAck,
    ExecuteRequest,
    Heartbeat,
    Outcome,
    Refused,
    RobotState,
)
from models.wire.telemetry import Status
from models.wire.tracking import Summary, Trajectory
from runtime.zenoh_cli import free_port
from tools.doubles.robot_stack import RobotStack, wait_for
from tools.doubles.stand_in_evolver import RUN as STACK_RUN
from tools.doubles.zero_workers import synthetic_episode

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent


def fuzz(examples: int) -> settings:
    return settings(
        max_examples=examples,
        deadline=None,
        database=None,
        print_blob=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


# --- payloads ---------------------------------------------------------------------------

LEAF = (
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**64 - 1)
    | st.floats()
    | st.text(max_size=20)
    | st.binary(max_size=20)
)
#: Map keys as MessagePack allows them: text and binary (a decoder sees both).
KEY = st.text(max_size=12) | st.binary(max_size=4)
GARBAGE = st.recursive(
    LEAF,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(KEY, inner, max_size=5),
    max_leaves=30,
)
HUGE: tuple[Callable[[], Any], ...] = (
    lambda: list(range(100_001)),
    lambda: [[0.0] * N_JOINTS] * 1001,
    lambda: [{"id": 0}] * 1001,
    lambda: "x" * 100_001,
    lambda: {str(i): i for i in range(20_000)},
    lambda: [[[[[[[[[[[]]]]]]]]]]] * 1000,
)
#: Values wrong for almost any field. No number in (0, 0.5]: a speed like that could
#: repair a ticket that was signed for another speed.
WRONG = st.sampled_from(
    [
        float("nan"),
        float("inf"),
        float("-inf"),
        -1,
        0,
        1,
        2,
        -1.5,
        7.5,
        1e308,
        -1e308,
        2**63 - 1,
        -(2**63),
        2**64 - 1,
        True,
        False,
        None,
        "",
        "x" * 10_001,
        "\x00",
        b"\xff\xfe",
        [],
        {},
        [None],
        {"": None},
        {b"k": 1, "k": 2},
    ]
)
#: Each drawn value is a fresh object: a later mutation may go inside it.
ADVERSARIAL = WRONG.map(copy.deepcopy) | GARBAGE | st.sampled_from(HUGE).map(lambda make: make())


def pack(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def containers(message: Any, largest: int = 100) -> list[Any]:
    """Every map and list in ``message`` with at most ``largest`` entries, each once, in a
    fixed order. Larger ones are left whole: a huge value is damage enough, and one shared
    by many entries would grow with each mutation inside it."""
    found: list[Any] = []
    seen: set[int] = set()
    todo = [message]
    while todo:
        node = todo.pop()
        if id(node) in seen or len(node) > largest:
            continue
        seen.add(id(node))
        found.append(node)
        values = node.values() if isinstance(node, dict) else node
        todo.extend(v for v in values if isinstance(v, dict | list))
    return found


@st.composite
def mutated(draw: st.DrawFn, base: dict[str, Any]) -> dict[str, Any]:
    """``base`` with one to three of its maps or lists, at any depth, damaged: an entry
    replaced or removed, or an unknown one added."""
    message = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        parent = draw(st.sampled_from(containers(message)))
        keys = list(parent) if isinstance(parent, dict) else list(range(len(parent)))
        how = draw(st.sampled_from(["replace", "replace", "delete", "add"])) if keys else "add"
        if how == "replace":
            parent[draw(st.sampled_from(keys))] = draw(ADVERSARIAL)
        elif how == "delete":
            del parent[draw(st.sampled_from(keys))]
        elif isinstance(parent, dict):  # an unknown key, and perhaps a binary one too
            parent[draw(st.text(max_size=12))] = draw(ADVERSARIAL)
            if draw(st.booleans()):
                parent[draw(st.binary(max_size=4))] = draw(ADVERSARIAL)
        else:
            parent.append(draw(ADVERSARIAL))
    return message


@st.composite
def payloads(draw: st.DrawFn, bases: st.SearchStrategy[dict[str, Any]]) -> bytes | None:
    """Raw bytes, random MessagePack, or a message drawn from ``bases``: as it is, damaged
    inside, cut short, or with a wrong ``v`` or ``kind``."""
    how = draw(
        st.sampled_from(
            ["raw", "garbage", "intact", "mutated", "mutated", "mutated", "truncated", "tag"]
        )
    )
    if how == "raw":
        return draw(st.none() | st.binary(max_size=600))
    if how == "garbage":
        return pack(draw(GARBAGE | st.dictionaries(KEY, GARBAGE, max_size=8)))
    base = draw(bases)
    if how == "intact":
        return pack(base)
    if how == "mutated":
        return pack(draw(mutated(base)))
    if how == "truncated":
        whole = pack(base)
        return whole[: draw(st.integers(0, len(whole) - 1))]
    tag = draw(st.sampled_from(["v", "kind"]))
    return pack({**base, tag: draw(WRONG | st.text(max_size=10))})


#: Over the decoders' 16 MB limit, as every role's first example.
OVERSIZE = b"\xc6" + (MAX_PAYLOAD + 1).to_bytes(4, "big") + bytes(MAX_PAYLOAD + 1)


def message(encoded: bytes) -> dict[str, Any]:
    return msgpack.unpackb(encoded)


MOTION = sample_kick().to_dict()


@st.composite
def motions(draw: st.DrawFn) -> dict[str, Any]:
    """The sample kick, or the sample kick with one angle far outside every joint limit."""
    motion = copy.deepcopy(MOTION)
    if draw(st.integers(0, 2)) == 0:
        k, j = draw(st.integers(0, 3)), draw(st.integers(0, N_JOINTS - 1))
        motion["keyframes"][k][j] = draw(st.floats(3.2, 1e6) | st.floats(-1e6, -3.2))
    return motion


def ask(session: zenoh.Session, key: str, payload: bytes | None, timeout: float = 15.0):
    """(ok, payload) of the one reply to a query; fails unless exactly one arrives."""
    replies = list(session.get(key, payload=payload, timeout=timeout))
    assert len(replies) == 1, f"{len(replies)} replies from {key} (it stopped answering?)"
    reply = replies[0]
    if reply.ok is not None:
        return True, reply.ok.payload.to_bytes()
    return False, reply.err.payload.to_bytes()


class Decoded:
    """What a decoder makes of a payload, in this process: the message, or refused (an
    InputError naming what is wrong), or crashed (any other exception: a bug)."""

    def __init__(self, decode: Callable[[], Any]) -> None:
        self.message: Any = None
        self.crash: BaseException | None = None
        try:
            self.message = decode()
        except InputError:
            pass
        except Exception as exc:
            self.crash = exc

    @property
    def valid(self) -> bool:
        return self.message is not None

    def no_crash(self) -> None:
        if self.crash is not None:
            raise AssertionError(f"the decoder crashed: {self.crash!r}") from self.crash


def drain(proc: subprocess.Popen) -> list[bytes]:
    """Read a process's stderr to the end, so its log (a line for each refusal) never
    fills the pipe and blocks it; the lines read so far."""
    lines: list[bytes] = []

    def run() -> None:
        for line in proc.stderr:
            lines.append(line)

    threading.Thread(target=run, daemon=True).start()
    return lines


def open_peer(listen: str) -> zenoh.Session:
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps([listen]))
    return zenoh.open(config)


# --- the worker ---------------------------------------------------------------------------

WORKER_SETTINGS = default_settings("mujoco").with_(episode_s=0.05)
#: Valid requests among the fuzz are simulated for real: at most this many physics steps.
MAX_STEPS = 500


@st.composite
def eval_requests(draw: st.DrawFn) -> dict[str, Any]:
    """A short batch of genomes and motions, now and then for the engine this worker
    does not run."""
    engine = draw(st.sampled_from(["mujoco", "mujoco", "mujoco", "bullet"]))
    items = []
    for i in range(draw(st.integers(1, 2))):
        if draw(st.booleans()):
            bits = np.array(draw(st.lists(st.integers(0, 1), min_size=416, max_size=416)))
            items.append(EvalItem(i, genome=genome.to_hex(bits)))
        else:
            items.append(EvalItem(i, genome=None, motion=sample_kick(), scenario=Scenario()))
    settings = default_settings(engine).with_(episode_s=WORKER_SETTINGS.episode_s)
    request = message(EvalRequest("fz", engine, settings, Scenario(), tuple(items)).encode())
    if items[-1].motion is not None:
        request["items"][-1]["motion"] = draw(motions())
    return request


def test_the_worker_answers_every_payload_and_keeps_serving(zsession, workers):
    proc = workers.start("fuzzed")
    key = WORKER_EVAL.build(role="primary", engine="mujoco", worker="fuzzed")

    @fuzz(120)
    @given(payload=payloads(eval_requests()))
    @example(payload=OVERSIZE)
    def check(payload: bytes | None) -> None:
        local = Decoded(lambda: EvalRequest.decode(payload))
        if local.valid:
            s = local.message.settings
            assume(s.episode_s / s.timestep * len(local.message.items) <= MAX_STEPS)
        ok, reply = ask(zsession, key, payload)
        if ok:
            event("evaluated")
            assert local.valid
            assert EvalReply.decode(reply).batch == "fz"
        else:
            why = decode_error(reply)
            event(f"refused: {why.split(':')[0]}")
            assert not why.startswith("undecodable"), why
            # A decoding failure must say what is wrong, not pass for a simulator failure.
            assert local.valid or not why.startswith("evaluation failed"), why
        local.no_crash()

    check()
    assert proc.poll() is None, "the worker died"
    request = EvalRequest(
        "after", "mujoco", WORKER_SETTINGS, Scenario(), (EvalItem(0, motion=sample_kick()),)
    )
    ok, reply = ask(zsession, key, request.encode())
    assert ok and [i for i, _ in EvalReply.decode(reply).episodes] == [0]


# --- the pool, on the other side of the worker's key ------------------------------------


def test_the_pool_survives_every_reply_a_worker_can_send(zsession, peer):
    """A worker that answers every batch with the same fuzzed reply: the pool must take a
    good one and refuse a bad one (then give up after its retries), never hang or crash."""
    episode = synthetic_episode("mujoco", 0)
    good = message(EvalReply("b0", "liar", ((0, episode),)).encode())
    replies = st.tuples(st.sampled_from(["reply", "reply", "error"]), payloads(st.just(good)))
    key = WORKER_EVAL.build(role="primary", engine="mujoco", worker="liar")
    answer: list[tuple[str, bytes | None]] = []

    def liar(query: zenoh.Query) -> None:
        how, payload = answer[0]
        try:
            if how == "reply":
                query.reply(key, payload or b"")
            else:
                query.reply_err(payload or b"")
        finally:
            query.drop()

    with peer() as session:
        queryable = session.declare_queryable(key, liar)
        token = session.liveliness().declare_token(
            WORKER_TOKEN.build(role="primary", engine="mujoco", worker="liar")
        )
        try:

            @fuzz(150)
            @given(reply=replies)
            def check(reply: tuple[str, bytes | None]) -> None:
                answer[:] = [reply]
                how, payload = reply
                local = Decoded(lambda: EvalReply.decode(payload))
                taken = local.message
                valid = how == "reply" and taken is not None and taken.batch == "b0"
                valid = valid and [i for i, _ in taken.episodes] == [0]
                pool = WorkerPool(zsession, "mujoco", timeout_s=2.0, rest_s=0.001)
                stop = threading.Event()
                timer = threading.Timer(5.0, stop.set)  # a lost batch would hang evaluate
                timer.start()
                try:
                    assert pool.wait_for_workers(1, 10)
                    items = [EvalItem(0, genome="0" * genome.HEX_DIGITS)]
                    try:
                        results = pool.evaluate(items, WORKER_SETTINGS, Scenario(), 1, stop=stop)
                        event("taken")
                        assert valid and list(results) == [0]
                    except PoolError:
                        event("given up")
                        assert not valid
                finally:
                    timer.cancel()
                    pool.close()
                local.no_crash()

            check()
        finally:
            token.undeclare()
            queryable.undeclare()


# --- the evolver --------------------------------------------------------------------------

RUN = """
[run]
population = 6
generations = 2
engine = "mujoco"
seed = 3
[sim]
episode_s = 0.5
[gate]
threshold = 0.0
elites = 0
trials = 2
validator_workers = 0
max_speed = 0.5
"""


class Evolver:
    """A finished short run whose ``dualsim-evolver --serve`` keeps serving, and a session
    that talks to it."""

    def __init__(
        self, db: Path, session: zenoh.Session, proc: subprocess.Popen, log: list[bytes]
    ) -> None:
        self.db, self.session, self.proc, self.log = db, session, proc, log

    def gate(self, verb: str, payload: bytes | None) -> tuple[bool, bytes]:
        return ask(self.session, RUN_GATE.build(run="fz", verb=verb), payload)

    def candidates(self) -> list[dict[str, Any]]:
        ok, reply = self.gate("list", GateRequest("list").encode())
        assert ok, decode_error(reply)
        return GateReply.decode(reply).to_dict()["candidates"]

    def status(self) -> Status:
        ok, reply = ask(self.session, RUN_STATUS.build(run="fz"), None)
        assert ok
        return Status.decode(reply)

    def check_healthy(self) -> None:
        assert self.proc.poll() is None, "the evolver died"
        assert self.status().run == "fz"
        assert self.candidates()
        with sqlite3.connect(f"file:{self.db}?mode=ro", uri=True) as con:
            assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]


@pytest.fixture(scope="module")
def evolver(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Evolver]:
    tmp = tmp_path_factory.mktemp("fuzz-evolver")
    (tmp / "run.toml").write_text(RUN)
    db = tmp / "fuzz.db"
    ours, theirs = f"tcp/127.0.0.1:{free_port()}", f"tcp/127.0.0.1:{free_port()}"
    with open_peer(ours) as session:
        cmd = [str(BIN / "dualsim-evolver"), "run", "--db", str(db), "--run-file"]
        cmd += [str(tmp / "run.toml"), "--local-workers", "1", "--run-id", "fz", "--serve"]
        proc = subprocess.Popen(
            [*cmd, "-e", ours, "-l", theirs], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        evolver = Evolver(db, session, proc, drain(proc))
        try:
            deadline = time.monotonic() + 120
            while not _settled(evolver):
                assert proc.poll() is None, "the evolver exited"
                assert time.monotonic() < deadline, "the run did not finish in time"
                time.sleep(0.2)
            yield evolver
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _settled(evolver: Evolver) -> bool:
    """The run finished and every candidate has its verdict (its keys may not be
    declared yet: then there is no reply)."""

    def answer(key: str) -> bytes | None:
        replies = list(evolver.session.get(key, timeout=5))
        return replies[0].ok.payload.to_bytes() if replies and replies[0].ok else None

    status = answer(RUN_STATUS.build(run="fz"))
    if status is None or Status.decode(status).state != "finished":
        return False
    listing = answer(RUN_GATE.build(run="fz", verb="list"))
    candidates = [] if listing is None else GateReply.decode(listing).to_dict()["candidates"]
    return bool(candidates) and all(c["verdict"] for c in candidates)


def gate_requests(verb: str, candidates: list[str]) -> st.SearchStrategy[dict[str, Any]]:
    """A request for ``verb``, about a real candidate or not."""
    return st.builds(
        lambda *a: message(GateRequest(verb, *a).encode()),
        st.sampled_from(candidates) | st.text(max_size=30),
        st.sampled_from(["mock", "nao", "robot"]),
        st.floats(0.0, 1.0),
        st.text(max_size=50),
        st.text(max_size=20),
    )


@pytest.mark.world
@pytest.mark.parametrize("verb", GATE_VERBS)
def test_a_gate_verb_answers_every_payload_and_the_evolver_keeps_serving(evolver, verb):
    ids = [c["id"] for c in evolver.candidates()]
    other = GATE_VERBS[(GATE_VERBS.index(verb) + 1) % len(GATE_VERBS)]

    @fuzz(50)
    @given(payload=payloads(gate_requests(verb, ids) | gate_requests(other, ids)))
    def check(payload: bytes | None) -> None:
        local = Decoded(lambda: GateRequest.decode(payload, verb))
        ok, reply = evolver.gate(verb, payload)
        event("done" if ok else "refused")
        if ok:
            assert local.valid
            assert isinstance(GateReply.decode(reply), GateReply)
        else:
            assert not decode_error(reply).startswith("undecodable"), decode_error(reply)
        local.no_crash()

    check()
    evolver.check_healthy()


@pytest.mark.world
def test_the_posture_ticket_verb_answers_every_payload_and_the_evolver_keeps_serving(evolver):
    from models.wire.posture import POSTURE_VERB, PostureTicketRequest, decode_posture_ticket

    bases = st.fixed_dictionaries(
        {
            "v": st.just(1),
            "kind": st.just("posture_ticket_request"),
            "robot": st.text(max_size=20),
            "target": st.sampled_from(["mock", "nao", "robot"]),
            "command": st.sampled_from(["posture", "wake", "rest", "dance"]),
            "posture": st.sampled_from(["StandInit", "Crouch", "", "Headstand"]),
            "speed": st.floats(0.0, 1.0),
            "operator": st.text(max_size=20),
        }
    )

    @fuzz(50)
    @given(payload=payloads(bases))
    def check(payload: bytes | None) -> None:
        local = Decoded(lambda: PostureTicketRequest.decode(payload))
        ok, reply = evolver.gate(POSTURE_VERB, payload)
        event("issued" if ok else "refused")
        if ok:
            assert local.valid
            assert decode_posture_ticket(reply).robot == local.message.robot
        else:
            assert not decode_error(reply).startswith("undecodable"), decode_error(reply)
        local.no_crash()

    check()
    evolver.check_healthy()


@pytest.mark.world
def test_the_status_answers_whatever_the_query_carries(evolver):
    @fuzz(30)
    @given(payload=payloads(st.just({"v": 1, "kind": "status"})))
    def check(payload: bytes | None) -> None:
        ok, reply = ask(evolver.session, RUN_STATUS.build(run="fz"), payload)
        assert ok and Status.decode(reply).run == "fz"

    check()
    evolver.check_healthy()


def outcomes(candidates: list[str]) -> st.SearchStrategy[dict[str, Any]]:
    """A bridge's outcome report, for a real candidate or not, with a short trajectory."""
    trajectory = Trajectory([0.0, 0.1], [[0.0] * N_JOINTS] * 2, [[0.0] * N_JOINTS] * 2, [0, 1])
    return st.builds(
        lambda cid, state, progress: message(
            Outcome(
                "fz-x",
                "mocky",
                cid,
                "0" * 64,
                "mock",
                0.25,
                state,
                progress,
                "",
                time.time(),
                Summary(1.0, 2, 0.0, 0.0, [0.0] * N_JOINTS, 1.0, trajectory),
            ).encode()
        ),
        st.sampled_from(candidates) | st.text(max_size=20),
        st.sampled_from(EXECUTION_STATES),
        st.floats(0.0, 1.0),
    )


@pytest.mark.world
def test_the_outcome_subscriber_survives_every_payload(evolver):
    ids = [c["id"] for c in evolver.candidates()]

    @fuzz(150)
    @given(payload=payloads(outcomes(ids)))
    def check(payload: bytes | None) -> None:
        Decoded(lambda: Outcome.decode(payload)).no_crash()
        evolver.session.put(
            ROBOT_OUTCOME.build(robot="mocky", execution="fz-x"),
            payload or b"",
            congestion_control=zenoh.CongestionControl.BLOCK,
        )

    check()
    # The subscriber handles samples in order: once this one is stored, all were handled.
    # It names no ticket the gate issued, so the gate says it ignores it, and why.
    probe = Outcome(
        "fz-probe", "mocky", ids[0], "0" * 64, "mock", 0.25, "running", 0.5, "", 1.0, Summary()
    )
    evolver.session.put(ROBOT_OUTCOME.build(robot="mocky", execution="fz-probe"), probe.encode())
    deadline = time.monotonic() + 30
    while not any(b"outcome fz-probe on mocky ignored" in line for line in evolver.log):
        assert time.monotonic() < deadline, "the outcome subscriber stopped handling outcomes"
        time.sleep(0.1)
    evolver.check_healthy()


# --- the bridge ---------------------------------------------------------------------------

WRONG_KEY = b"\x07" * 32


class WatchedBridge:
    """A ``dualsim-bridge`` on an in-process mock robot, watched: every state it
    publishes is checked for a running execution."""

    def __init__(self, stack: RobotStack) -> None:
        self.stack = stack
        self.executions: set[str] = set()
        self._sub = stack.session.declare_subscriber(
            ROBOT_STATE.build(robot=stack.robot), self._on_state
        )

    def _on_state(self, sample: zenoh.Sample) -> None:
        state = RobotState.decode(sample.payload.to_bytes())
        if state.busy or state.execution:
            self.executions.add(state.execution or "busy")

    def pose(self) -> tuple[np.ndarray, np.ndarray, int]:
        """(commanded angles, measured angles, motion commands received) of the robot."""
        seq = self.stack.state.seq
        state = self.stack.wait(lambda: self.stack.state.seq > seq and self.stack.state, "state")
        return self.stack.commanded(), np.array(state.joints), self.stack.motion_commands()

    def close(self) -> None:
        self._sub.undeclare()


@pytest.fixture(scope="module")
def bridge(tmp_path_factory: pytest.TempPathFactory) -> Iterator[WatchedBridge]:
    with RobotStack(tmp_path_factory.mktemp("fuzz-bridge"), robot="fz") as stack:
        watched = WatchedBridge(stack)
        try:
            yield watched
        finally:
            watched.close()


@pytest.fixture
def unmoved(bridge: WatchedBridge) -> Iterator[WatchedBridge]:
    """The robot must be where it was, the bridge still publishing, no execution begun."""
    before = bridge.pose()
    yield bridge
    commanded, measured, commands = bridge.pose()  # a fresh state: still publishing
    assert bridge.stack.bridge.poll() is None, "the bridge died"
    assert not bridge.executions and not bridge.stack.outcomes
    assert commands == before[2], "the robot was sent a motion"
    np.testing.assert_allclose(commanded, before[0], atol=1e-9)
    np.testing.assert_allclose(measured, before[1], atol=0.02)


#: The speed the bridge is asked for and the ticket's other speed: odd values, so that no
#: mutation can restore the one a ticket was signed for.
SPEED, OTHER_SPEED = 0.2468, 0.1357
CANDIDATE = "cand-0xfeedface"
FLAWS = ("forged", "expired", "motion", "target", "speed", "signature", "nonce", "candidate")


@st.composite
def execute_requests(draw: st.DrawFn, key: bytes) -> dict[str, Any]:
    """An execute request whose ticket the bridge must refuse, however it is damaged
    after: forged, expired, for another motion, target or speed, or signed right and then
    altered. Now and then the target or speed is one the bridge refuses first."""
    motion = draw(motions())
    target = draw(st.sampled_from(["mock", "mock", "mock", "nao"]))
    speed = draw(st.sampled_from([SPEED, SPEED, SPEED, 0.75, 1.0]))
    flaw = draw(st.sampled_from(FLAWS))
    right = sample_kick().content_hash()
    on = {"robot": "fz", "run": STACK_RUN}  # the fuzzed bridge's robot, the stack's run
    play, other = Playback(1.0, speed, 0.2), Playback(1.0, OTHER_SPEED, 0.2)
    signed = {
        "forged": lambda: sign(WRONG_KEY, right, CANDIDATE, target, play, **on),
        "expired": lambda: sign(key, right, CANDIDATE, target, play, **on, now=time.time() - 1e4),
        "motion": lambda: sign(key, "f" * 64, CANDIDATE, target, play, **on),
        "target": lambda: sign(
            key, right, CANDIDATE, "nao" if target == "mock" else "mock", play, **on
        ),
        "speed": lambda: sign(key, right, CANDIDATE, target, other, **on),
    }.get(flaw, lambda: sign(key, right, CANDIDATE, target, play, **on))()
    ticket = signed.to_dict()
    if flaw == "signature":
        digits = ticket["signature"]
        ticket["signature"] = ("1" if digits[0] == "0" else "0") + digits[1:]
    elif flaw in ("nonce", "candidate"):
        ticket[flaw] += "x"
    request = message(ExecuteRequest(sample_kick(), signed, target, speed).encode())
    return request | {"motion": motion, "ticket": ticket}


@pytest.mark.world
def test_execute_refuses_every_payload_and_nothing_moves(unmoved):
    stack = unmoved.stack
    stack.heartbeats(True)  # the dead-man held: only the ticket and the checks stand in the way
    stack.reset_estop()  # another test may have latched it: every refusal would be "estop"
    key = ROBOT_EXECUTE.build(robot=stack.robot)
    try:
        stack.wait(lambda: 0 <= stack.state.heartbeat_age < 0.5, "the operator's heartbeat")

        # Half of them intact: only the ticket, the target or the speed is wrong.
        requests = execute_requests(stack.key)

        @fuzz(150)
        @given(payload=payloads(requests) | requests.map(pack))
        @example(payload=OVERSIZE)
        def check(payload: bytes | None) -> None:
            ok, reply = ask(stack.session, key, payload)
            assert not ok, "the bridge accepted an execution"
            refused = Refused.decode(reply)
            event(f"refused: {refused.code}")
            assert refused.code != "internal", refused.reason  # the bridge failed
            assert refused.code != "estop", "the e-stop refused it: the checks went untested"
            Decoded(lambda: ExecuteRequest.decode(payload)).no_crash()

        check()
    finally:
        stack.heartbeats(False)


@pytest.mark.world
def test_the_estop_subscriber_and_queryable_stop_on_anything(unmoved):
    stack, world = unmoved.stack, unmoved.stack.mock.world
    key = ROBOT_ESTOP.build(robot=stack.robot)
    bases = st.builds(
        lambda o, r: {"v": 1, "kind": "estop", "operator": o, "reason": r},
        st.text(max_size=20),
        st.text(max_size=50),
    )

    @fuzz(40)
    @given(payload=payloads(bases), query=st.booleans())
    def check(payload: bytes | None, query: bool) -> None:
        if query:
            ok, reply = ask(stack.session, key, payload)
            assert ok and EstopAck.decode(reply) == EstopAck(stack.robot, False, "")
        else:
            stack.session.put(key, payload or b"")

    check()
    sent = time.monotonic()
    stack.estop("after the fuzz")  # the subscriber still stops the robot
    wait_for(
        lambda: any(t >= sent for t in list(world.generator.kills)), "the e-stop's killAll", 10.0
    )


@pytest.mark.world
def test_the_heartbeat_subscriber_ignores_garbage_and_still_beats(unmoved):
    stack = unmoved.stack
    key = ROBOT_HEARTBEAT.build(robot=stack.robot)
    bases = st.builds(
        lambda o, s: message(Heartbeat(o, s).encode()), st.text(max_size=20), st.integers(0, 2**63)
    )

    @fuzz(60)
    @given(payload=payloads(bases))
    def check(payload: bytes | None) -> None:
        stack.session.put(key, payload or b"")

    check()
    stack.wait(lambda: stack.state.heartbeat_age > 0.3, "the fuzz's heartbeats to age")
    stack.session.put(key, Heartbeat("after", 1).encode())
    stack.wait(lambda: 0 <= stack.state.heartbeat_age < 0.3, "a fresh heartbeat to count")


@pytest.mark.world
def test_the_outcome_queryable_answers_nothing_for_no_execution(unmoved):
    stack = unmoved.stack

    @fuzz(20)
    @given(payload=payloads(st.just({"v": 1, "kind": "outcome"})))
    def check(payload: bytes | None) -> None:
        key = ROBOT_OUTCOME.wildcard(robot=stack.robot)
        assert list(stack.session.get(key, payload=payload, timeout=5)) == []

    check()
