"""The pool at scale: 64 zero-cost workers on real Zenoh sessions over loopback TCP, 10,000
evaluations, none lost, none twice. The overhead is printed; ``dualsim-lab bench scale``
measures it properly."""

from __future__ import annotations

import contextlib
import os
import threading
import time
from pathlib import Path

import pytest

from evolver.pool.scheduler import WorkerPool
from lab.bench.scale import ENGINE, genome_items, run_pass, zero_cost_workers

pytestmark = pytest.mark.slow
WORKERS, EVALUATIONS = 64, 10_000


def test_64_workers_evaluate_10000_items_none_lost_none_twice(zsession, endpoint):
    with zero_cost_workers(endpoint, WORKERS) as served:
        pool = WorkerPool(zsession, ENGINE, timeout_s=60)
        try:
            assert pool.wait_for_workers(WORKERS, 60)
            run = run_pass(pool, genome_items(EVALUATIONS), 0)
        finally:
            pool.close()
    print(
        f"\n{WORKERS} workers, {EVALUATIONS} evaluations in {run.batches} batches of "
        f"{run.batch_size}: {run.wall_s:.2f} s, {run.overhead_ms:.3f} ms per evaluation"
    )
    assert run.results == EVALUATIONS
    assert run.lost == 0 and run.duplicated == 0  # each id delivered exactly once
    assert run.mismatched == 0  # and with its own episode
    assert run.redispatched == 0
    assert served.items == EVALUATIONS  # no worker was asked for an item twice
    assert run.workers_used == WORKERS


def dispatchers_cpu() -> float:
    """CPU seconds the pool's dispatcher threads (``pool-*``) have used: theirs alone, not
    the test process's other threads (a parallel run's process holds others)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0
    for t in threading.enumerate():
        if t.name.startswith("pool-") and t.native_id is not None:
            with contextlib.suppress(OSError):
                fields = Path(f"/proc/self/task/{t.native_id}/stat").read_text()
                utime, stime = fields.rsplit(")", 1)[1].split()[11:13]
                total += int(utime) + int(stime)
    return total / tick


def test_an_idle_pool_of_64_workers_costs_almost_no_cpu(zsession, endpoint):
    """Its 128 dispatcher threads sleep until there is work (they used to poll every 10 ms:
    a quarter of a core for nothing)."""
    with zero_cost_workers(endpoint, WORKERS):
        pool = WorkerPool(zsession, ENGINE, timeout_s=60)
        try:
            assert pool.wait_for_workers(WORKERS, 60)
            run_pass(pool, genome_items(100), 0)  # every dispatcher has run once
            cpu = dispatchers_cpu()
            time.sleep(1.0)
            cpu = dispatchers_cpu() - cpu
        finally:
            pool.close()
    assert cpu < 0.1, f"{cpu * 1000:.0f} ms CPU in 1 s idle"
