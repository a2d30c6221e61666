"""The evolver's pool over real Zenoh and real worker processes, under faults."""

from __future__ import annotations

import os
import signal
import threading

import numpy as np
import pytest
import zenoh

from evolver.pool.scheduler import WorkerPool
from models.motion import genome
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.wire.evaluation import EvalItem
from models.wire.keys import WORKER_EVAL, WORKER_TOKEN

SETTINGS = default_settings("mujoco").with_(episode_s=1.0)


def items(n: int, seed: int = 0) -> list[EvalItem]:
    rng = np.random.default_rng(seed)
    return [EvalItem(i, genome=genome.to_hex(rng.integers(0, 2, genome.N_BITS))) for i in range(n)]


def run_pool(pool: WorkerPool, work: list[EvalItem], batch_size: int, on_batch=None):
    batches = []

    def record(batch):
        batches.append(batch)
        if on_batch:
            on_batch(batch)

    results = pool.evaluate(work, SETTINGS, Scenario(), batch_size, record)
    seen = [i for b in batches for i, _ in b.episodes]
    return results, batches, seen


def test_work_is_spread_over_the_workers_and_every_item_comes_back(zsession, workers):
    workers.start("a")
    workers.start("b")
    pool = WorkerPool(zsession, "mujoco", timeout_s=30)
    try:
        assert pool.wait_for_workers(2, 10)
        work = items(16)
        results, batches, seen = run_pool(pool, work, 2)
    finally:
        pool.close()
    assert sorted(results) == list(range(16))
    assert sorted(seen) == list(range(16))  # each item delivered exactly once
    assert {b.worker for b in batches} == {"a", "b"}


def test_a_pool_takes_only_the_workers_of_its_role(zsession, workers):
    """Evolution's pool and the gate's, on the same engine: each worker serves one."""
    workers.start("evolving", role="primary")
    workers.start("validating", role="validation")
    primary = WorkerPool(zsession, "mujoco", role="primary", timeout_s=30)
    validation = WorkerPool(zsession, "mujoco", role="validation", timeout_s=30)
    try:
        assert primary.wait_for_workers(1, 10) and validation.wait_for_workers(1, 10)
        _, by_primary, _ = run_pool(primary, items(4), 1)
        _, by_validation, _ = run_pool(validation, items(4, 1), 1)
        assert [w["id"] for w in primary.workers()] == ["evolving"]
        assert [w["id"] for w in validation.workers()] == ["validating"]
    finally:
        primary.close()
        validation.close()
    assert {b.worker for b in by_primary} == {"evolving"}
    assert {b.worker for b in by_validation} == {"validating"}


def test_a_worker_killed_mid_batch_loses_nothing(zsession, workers):
    victim = workers.start("victim")
    workers.start("survivor")
    pool = WorkerPool(zsession, "mujoco", timeout_s=30)
    killed = threading.Event()

    def kill_victim(batch):
        if not killed.is_set():
            os.kill(victim.pid, signal.SIGKILL)  # it is in the middle of its next batch
            killed.set()

    try:
        assert pool.wait_for_workers(2, 10)
        results, batches, seen = run_pool(pool, items(20, 1), 2, kill_victim)
    finally:
        pool.close()
    assert killed.is_set()
    assert sorted(results) == list(range(20))
    assert sorted(seen) == list(range(20))
    assert batches[-1].worker == "survivor"


def test_a_stalled_worker_times_out_and_its_batch_moves_on(zsession, workers):
    stalled = workers.start("stalled")
    workers.start("healthy")
    pool = WorkerPool(zsession, "mujoco", timeout_s=2.0, rest_s=0.5)
    os.kill(stalled.pid, signal.SIGSTOP)  # hung, not dead: its token stays until the lease
    try:
        assert pool.wait_for_workers(2, 10)
        _results, batches, seen = run_pool(pool, items(8, 2), 1)
    finally:
        os.kill(stalled.pid, signal.SIGCONT)
        pool.close()
    assert sorted(seen) == list(range(8))
    assert {b.worker for b in batches} == {"healthy"}
    assert any(b.attempts >= 1 for b in batches)  # something was re-dispatched


def test_a_worker_replying_garbage_is_survived(zsession, workers, peer):
    workers.start("honest")
    with peer() as liar:
        key = WORKER_EVAL.build(role="primary", engine="mujoco", worker="liar")
        asked = threading.Event()

        def garbage(query: zenoh.Query) -> None:
            asked.set()
            query.reply(key, b"\x93\x01\x02\x03")
            query.drop()

        queryable = liar.declare_queryable(key, garbage)
        token = liar.liveliness().declare_token(
            WORKER_TOKEN.build(role="primary", engine="mujoco", worker="liar")
        )
        workers.wait(lambda alive: {"honest", "liar"} <= alive, "the liar's token")
        pool = WorkerPool(zsession, "mujoco", timeout_s=30, rest_s=0.2)
        try:
            assert pool.wait_for_workers(2, 10)
            _results, batches, seen = run_pool(pool, items(10, 3), 1)
        finally:
            pool.close()
            token.undeclare()
            queryable.undeclare()
    assert asked.is_set()
    assert sorted(seen) == list(range(10))
    assert {b.worker for b in batches} == {"honest"}


def test_work_waits_for_a_worker_that_joins_late(zsession, workers):
    pool = WorkerPool(zsession, "mujoco", timeout_s=30)
    out = {}
    thread = threading.Thread(target=lambda: out.update(run_pool(pool, items(4, 4), 2)[0]))
    try:
        thread.start()
        thread.join(0.5)
        assert thread.is_alive() and not out  # no worker yet: waiting, not failing
        workers.start("late")
        thread.join(60)
    finally:
        pool.close()
    assert sorted(out) == [0, 1, 2, 3]


def test_pool_ignores_other_engines(zsession, workers):
    workers.start("mj")
    pool = WorkerPool(zsession, "bullet", timeout_s=30)
    try:
        assert not pool.wait_for_workers(1, 0.5)
        assert pool.workers() == []
    finally:
        pool.close()


@pytest.mark.parametrize("size", [1, 3, 0])
def test_batch_sizes_cover_all_items(zsession, workers, size):
    workers.start("solo")
    pool = WorkerPool(zsession, "mujoco", timeout_s=30)
    try:
        assert pool.wait_for_workers(1, 10)
        results, _, seen = run_pool(pool, items(7, 5), size)
    finally:
        pool.close()
    assert sorted(seen) == list(range(7)) == sorted(results)


def test_batches_stay_within_what_a_worker_accepts(zsession, workers):
    """A pool told that workers take 200 physics steps a request, for items of 25 steps
    (0.05 s at 2 ms): batches of at most 8, whatever size was asked for; an item of more
    steps than that is refused before anything is sent."""
    from evolver.pool.scheduler import PoolError
    from models.wire.evaluation import request_steps

    short = default_settings("mujoco").with_(episode_s=0.05, timestep=0.002)
    assert request_steps(short, 1) == 25
    pool = WorkerPool(zsession, "mujoco", timeout_s=30, max_request_steps=200)
    try:
        with pytest.raises(PoolError, match="more than a worker accepts"):
            pool.evaluate(items(1), short.with_(episode_s=0.5), Scenario())
        workers.start("capped")
        assert pool.wait_for_workers(1, 10)
        batches = []
        results = pool.evaluate(items(20), short, Scenario(), 20, batches.append)
    finally:
        pool.close()
    assert len(results) == 20
    assert max(len(b.episodes) for b in batches) == 8
