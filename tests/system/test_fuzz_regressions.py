"""What the fuzz suite (``tests/test_fuzz.py``) found, kept as plain, quick tests."""

from __future__ import annotations

import threading

import msgpack
import pytest

from evolver.pool.scheduler import WorkerPool
from models.gate.tickets import sign
from models.motion import genome
from models.motion.keyframes import sample_kick
from models.motion.speed import Playback
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.wire.codec import MessageError
from models.wire.evaluation import (
    MAX_ERROR,
    EvalItem,
    EvalReply,
    EvalRequest,
    decode_error,
    encode_error,
)
from models.wire.robot_protocol import ExecuteRequest
from tools.doubles.zero_workers import ZeroCostWorker, client_config, synthetic_episode

SETTINGS = default_settings("mujoco").with_(episode_s=0.05)
MIXED = {b"binary": 1, "text": 2}  # unknown keys of both kinds: sorting them raised TypeError


def _eval_with_mixed_scenario() -> dict:
    request = EvalRequest("b", "mujoco", SETTINGS, Scenario(), (EvalItem(0, motion=sample_kick()),))
    fields = msgpack.unpackb(request.encode())
    fields["scenario"] |= MIXED
    return fields


def _episodes_with_mixed_episode() -> dict:
    reply = EvalReply("b", "w", ((0, synthetic_episode("mujoco", 0)),))
    fields = msgpack.unpackb(reply.encode())
    fields["episodes"][0]["episode"] |= MIXED
    return fields


def _execute_with_mixed_ticket() -> dict:
    ticket = sign(
        b"k" * 32,
        sample_kick().content_hash(),
        "c",
        "mock",
        Playback(5.0, 0.25),
        robot="r",
        run="x",
    )
    fields = msgpack.unpackb(ExecuteRequest(sample_kick(), ticket, "mock", 0.25).encode())
    fields["ticket"] |= MIXED
    return fields


@pytest.mark.parametrize(
    ("decode", "fields"),
    [
        # models/scenario.py: the worker answered "evaluation failed: TypeError"
        (EvalRequest.decode, _eval_with_mixed_scenario),
        # models/episode.py: killed a pool dispatcher thread, losing its batch (a hang)
        (EvalReply.decode, _episodes_with_mixed_episode),
        # models/tickets.py: the bridge refused with code "internal"
        (ExecuteRequest.decode, _execute_with_mixed_ticket),
    ],
    ids=["eval scenario", "reply episode", "execute ticket"],
)
def test_a_binary_map_key_anywhere_is_refused_by_name(decode, fields):
    payload = msgpack.packb(fields(), use_bin_type=True)
    with pytest.raises(MessageError, match="must have only text keys"):
        decode(payload)


def test_an_error_about_a_huge_value_is_short_and_fits_its_reply():
    payload = msgpack.packb({"v": list(range(100_001)), "kind": "eval"})
    with pytest.raises(MessageError) as refused:
        EvalRequest.decode(payload)
    assert len(str(refused.value)) < 200  # it used to quote all 100,001 numbers
    # Whatever a check says, the error reply decodes (its text was over 10,000 characters).
    text = decode_error(encode_error("x" * 100_000))
    assert not text.startswith("undecodable") and len(text) == MAX_ERROR


def test_a_bug_decoding_a_reply_costs_the_pool_an_attempt_not_the_batch(
    zsession, endpoint, monkeypatch
):
    calls = []

    class Buggy(EvalReply):
        @classmethod
        def decode(cls, payload: bytes | None) -> EvalReply:
            calls.append(1)
            if len(calls) == 1:
                raise RuntimeError("a bug in a decoder")
            return EvalReply.decode(payload)

    monkeypatch.setattr("evolver.pool.scheduler.EvalReply", Buggy)
    worker = ZeroCostWorker(client_config(endpoint), "mujoco", "zero")
    pool = WorkerPool(zsession, "mujoco", timeout_s=5, rest_s=0.01)
    stop = threading.Event()
    timer = threading.Timer(10.0, stop.set)  # the lost batch used to hang evaluate forever
    timer.start()
    batches = []
    try:
        assert pool.wait_for_workers(1, 10)
        items = [EvalItem(0, genome="0" * genome.HEX_DIGITS)]
        results = pool.evaluate(items, SETTINGS, Scenario(), 1, batches.append, stop)
    finally:
        timer.cancel()
        pool.close()
        worker.close()
    assert list(results) == [0]
    assert [b.attempts for b in batches] == [1] and len(calls) == 2
