"""dualsim-worker over real Zenoh: answers batches, survives garbage, keeps serving."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import msgpack
import pytest
import zenoh

from models.motion import genome
from models.motion.keyframes import sample_kick
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.wire.evaluation import EvalItem, EvalReply, EvalRequest, decode_error
from models.wire.keys import WORKER_EVAL
from runtime.process import PARENT_ENV
from sims.task.evaluator import Evaluator


def ask(session: zenoh.Session, key: str, payload: bytes) -> tuple[bool, bytes]:
    replies = list(session.get(key, payload=payload, timeout=60))
    assert len(replies) == 1, f"{len(replies)} replies"
    r = replies[0]
    if r.ok is not None:
        return True, r.ok.payload.to_bytes()
    return False, r.err.payload.to_bytes()


def test_worker_answers_a_batch_exactly_as_the_evaluator_does(zsession, workers):
    workers.start("w-test")
    key = WORKER_EVAL.build(role="primary", engine="mujoco", worker="w-test")
    settings = default_settings("mujoco").with_(episode_s=2.0)
    rng = __import__("numpy").random.default_rng(3)
    hexes = [genome.to_hex(rng.integers(0, 2, genome.N_BITS)) for _ in range(3)]
    items = (
        *(EvalItem(i, genome=h) for i, h in enumerate(hexes)),
        EvalItem(7, motion=sample_kick()),
    )
    request = EvalRequest("b1", "mujoco", settings, Scenario(latency=0.02), items)
    ok, payload = ask(zsession, key, request.encode())
    assert ok, decode_error(payload)
    reply = EvalReply.decode(payload)
    assert reply.batch == "b1" and reply.worker == "w-test"
    got = dict(reply.episodes)
    with Evaluator("mujoco", settings) as ev:
        for item in items:
            want = ev.evaluate(item.resolve(), Scenario(latency=0.02)).to_dict()
            have = got[item.id].to_dict()
            want.pop("wall_s"), have.pop("wall_s")
            assert have == want


@pytest.mark.parametrize(
    ("payload", "expected"),
    [
        (b"\xc1garbage", "not MessagePack"),
        (msgpack.packb([1, 2, 3]), "must be a map"),
        (msgpack.packb({"v": 9, "kind": "eval"}), "schema version"),
        (msgpack.packb({"v": 1, "kind": "eval", "batch": "x"}), "missing field 'engine'"),
    ],
)
def test_worker_replies_to_garbage_with_an_error_and_keeps_serving(
    zsession, workers, payload, expected
):
    workers.start("w-garbage")
    key = WORKER_EVAL.build(role="primary", engine="mujoco", worker="w-garbage")
    ok, reply = ask(zsession, key, payload)
    assert not ok
    assert expected in decode_error(reply)
    good = EvalRequest(
        "b2",
        "mujoco",
        default_settings("mujoco").with_(episode_s=0.5),
        Scenario(),
        (EvalItem(0, genome="7" * 104),),
    )
    ok, reply = ask(zsession, key, good.encode())
    assert ok and EvalReply.decode(reply).episodes[0][1].upright_time == pytest.approx(0.5)
    assert workers.procs["w-garbage"].poll() is None


def test_worker_refuses_another_engine_and_bad_items(zsession, workers):
    workers.start("w-strict")
    key = WORKER_EVAL.build(role="primary", engine="mujoco", worker="w-strict")
    wrong = EvalRequest(
        "b3", "bullet", default_settings("bullet"), Scenario(), (EvalItem(0, genome="7" * 104),)
    )
    ok, reply = ask(zsession, key, wrong.encode())
    assert not ok and "runs mujoco, not bullet" in decode_error(reply)
    bad = msgpack.packb(
        {
            "v": 1,
            "kind": "eval",
            "batch": "b4",
            "engine": "mujoco",
            "settings": default_settings("mujoco").to_dict(),
            "scenario": {},
            "items": [{"id": 0, "genome": "zz"}],
        }
    )
    ok, reply = ask(zsession, key, bad)
    assert not ok and "non-hex character 'z'" in decode_error(reply)


def test_worker_refuses_a_request_of_too_many_physics_steps_and_keeps_serving(zsession, workers):
    workers.start("w-capped")
    key = WORKER_EVAL.build(role="primary", engine="mujoco", worker="w-capped")
    hours = default_settings("mujoco").with_(episode_s=3600.0, timestep=1e-5)
    huge = EvalRequest("b5", "mujoco", hours, Scenario(), (EvalItem(0, motion=sample_kick()),))
    ok, reply = ask(zsession, key, huge.encode())
    assert not ok and "360,000,000 physics steps" in decode_error(reply)
    assert "--max-steps 5,000,000" in decode_error(reply)
    fine = EvalRequest(
        "b6",
        "mujoco",
        default_settings("mujoco").with_(episode_s=0.5),
        Scenario(),
        (EvalItem(0, motion=sample_kick()),),
    )
    ok, reply = ask(zsession, key, fine.encode())
    assert ok and len(EvalReply.decode(reply).episodes) == 1


@pytest.mark.world
def test_a_worker_whose_parent_died_before_it_started_stops_at_once():
    """The race a killed evolver leaves: its worker, adopted by init before it could look
    at its parent, must not take init for the parent it waits on."""
    gone = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    env = {**os.environ, PARENT_ENV: gone.stdout.strip()}
    started = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "sims.worker", "--engine", "mujoco", "--exit-with-parent",
         "-e", "tcp/127.0.0.1:1"],
        env=env, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "parent process" in proc.stderr and time.monotonic() - started < 30
