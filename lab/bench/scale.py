"""``dualsim-lab bench scale``: the pool's own cost per evaluation, with many workers.

Zero-cost workers (:mod:`tools.doubles.zero_workers`: the real protocol, nothing
simulated) join a :class:`~evolver.pool.scheduler.WorkerPool` over real Zenoh sessions and
real TCP on loopback, a few helper processes holding them all, and the pool
evaluates a fixed set of genomes at each batch size. Everything the wall time
holds is overhead: Zenoh, the messages, the pool's scheduling. Every run is
checked: each item comes back once, paired with its own episode, and the workers
served no item twice.
"""

from __future__ import annotations

import argparse
import json
import logging
import resource
import subprocess
import sys
import time
import timeit
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import zenoh

from evolver.pool.scheduler import Batch, WorkerPool, auto_batch_size
from lab.bench.cluster import project
from models.motion import genome
from models.motion.keyframes import Motion
from models.robot.joints import STAND_INIT
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.vocab import Engine
from models.wire.evaluation import EvalItem, EvalReply, EvalRequest
from runtime.cli import renamed
from runtime.zenoh_cli import free_endpoint
from sims.task.evaluator import Evaluator
from tools.doubles.zero_workers import synthetic_episode

ENGINE: str = (
    Engine.MUJOCO
)  # what the zero-cost workers claim; the protocol needs a real engine's name
SETTINGS = default_settings(ENGINE)


def peer_session(endpoint: str) -> zenoh.Session:
    """The pool's session: a peer listening on ``endpoint``, multicast scouting off."""
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps([endpoint]))
    return zenoh.open(config)


def genome_items(n: int, seed: int = 0) -> list[EvalItem]:
    rng = np.random.default_rng(seed)
    return [EvalItem(i, genome=genome.to_hex(rng.integers(0, 2, genome.N_BITS))) for i in range(n)]


@dataclass
class Served:
    """What the zero-cost workers answered, counted by their helper processes."""

    batches: int = 0
    items: int = 0


@contextmanager
def zero_cost_workers(
    endpoint: str, workers: int, hosts: int = 1, prefix: str = "zero"
) -> Iterator[Served]:
    """``workers`` zero-cost workers in ``hosts`` helper processes, connected to ``endpoint``;
    on exit they are stopped and the returned :class:`Served` holds what they answered."""
    served = Served()
    procs: list[subprocess.Popen[str]] = []
    try:
        for h in range(hosts):
            n = workers // hosts + (h < workers % hosts)
            cmd = [sys.executable, "-m", "tools.doubles.zero_workers", "-n", str(n), "-e", endpoint]
            procs.append(
                subprocess.Popen(
                    [*cmd, "--prefix", f"{prefix}{h}"],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    text=True,
                )
            )
        yield served
    finally:
        for proc in procs:
            try:
                out, _ = proc.communicate("", timeout=30)  # closing stdin stops it
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
                continue
            lines = out.strip().splitlines()
            if proc.returncode == 0 and lines:
                counts = json.loads(lines[-1])
                served.batches += counts["batches"]
                served.items += counts["items"]


@dataclass(frozen=True)
class ScaleRun:
    """One pass: ``evaluations`` items through the pool at one batch size."""

    evaluations: int
    batch_size: int
    batches: int
    wall_s: float
    pool_cpu_s: float
    #: Item ids delivered through ``on_batch`` (repeats counted), and the distinct ones
    #: among those asked for.
    delivered: int
    distinct: int
    #: Entries in the result ``evaluate`` returned.
    results: int
    #: Results whose episode is not their item's own (the synthetic fitness is the id).
    mismatched: int
    #: Batches that had to be sent again, and the workers that answered any.
    redispatched: int
    workers_used: int

    @property
    def lost(self) -> int:
        return self.evaluations - self.distinct

    @property
    def duplicated(self) -> int:
        return self.delivered - self.distinct

    @property
    def overhead_ms(self) -> float:
        """Wall time per evaluation: all of it is overhead, the engine costs nothing."""
        return 1000 * self.wall_s / self.evaluations


def run_pass(pool: WorkerPool, items: list[EvalItem], batch_size: int) -> ScaleRun:
    """Evaluate ``items`` once through ``pool`` and check what came back."""
    batches: list[Batch] = []
    cpu0, t0 = time.process_time(), time.perf_counter()
    results = pool.evaluate(items, SETTINGS, Scenario(), batch_size, batches.append)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    seen = [i for b in batches for i, _ in b.episodes]
    return ScaleRun(
        evaluations=len(items),
        batch_size=batch_size or auto_batch_size(len(items), pool.alive()),
        batches=len(batches),
        wall_s=wall,
        pool_cpu_s=cpu,
        delivered=len(seen),
        distinct=len(set(seen) & {i.id for i in items}),
        results=len(results),
        mismatched=sum(1 for i, (e, _) in results.items() if e.fitness != i),
        redispatched=sum(b.attempts for b in batches),
        workers_used=len({b.worker for b in batches}),
    )


def codec_us(batch_size: int) -> dict[str, float]:
    """Microseconds per item to encode and decode one batch's request and reply, in-process."""
    items = tuple(genome_items(batch_size))
    request = EvalRequest("b0", ENGINE, SETTINGS, Scenario(), items)
    reply = EvalReply("b0", "w", tuple((i.id, synthetic_episode(ENGINE, i.id)) for i in items))
    req, rep = request.encode(), reply.encode()
    calls = {
        "pool: encode request": request.encode,
        "pool: decode reply": lambda: EvalReply.decode(rep),
        "worker: decode request": lambda: EvalRequest.decode(req),
        "worker: encode reply": reply.encode,
    }
    n = max(20, 2000 // batch_size)
    return {
        name: 1e6 * timeit.timeit(call, number=n) / n / batch_size for name, call in calls.items()
    }


#: The batch sizes measured unless --batch-size says others.
BATCH_SIZES = (0, 1, 100)


def _size(text: str) -> int:
    try:
        size = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if size < 0:
        raise argparse.ArgumentTypeError("a batch size is 0 (automatic) or more")
    return size


def cluster_report(overhead_s: float) -> None:
    """The paper-scale run on 2 cores here and on a lab cluster, with this overhead."""
    with Evaluator(Engine.BULLET) as ev:
        stand = Motion(np.tile(STAND_INIT, (4, 1)), np.ones(4))
        ev.evaluate(stand)
        standing = min(ev.evaluate(stand).wall_s for _ in range(3))
    print(
        f"  paper-scale run (120 x 500, PyBullet, an evolved population; standing episode "
        f"{1000 * standing:.0f} ms on one core here, scheduling {1000 * overhead_s:.2f} ms/eval):"
    )
    for workers, where in ((2, "this machine, 2 cores"), (32, "4 machines x 8 cores")):
        p = project(workers, standing, overhead_s)
        print(f"    {where:<24} {p.wall_s / 60:6.1f} min, workers busy {p.busy:.1%}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-lab bench scale", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--workers", type=int, default=64, help="zero-cost workers (64)")
    parser.add_argument("--evaluations", type=int, default=10_000, help="per pass (10000)")
    parser.add_argument(
        "--batch-size",
        type=_size,
        action="append",
        dest="batch_sizes",
        metavar="N",
        help="a batch size to measure, 0 = the pool's automatic size (repeatable; default "
        + ", ".join(map(str, BATCH_SIZES))
        + ")",
    )
    renamed(parser, "--batch-sizes", "--batch-size, repeated (--batch-size 0 --batch-size 100)")
    parser.add_argument(
        "--repeats", type=int, default=2, metavar="N", help="passes per batch size (2)"
    )
    parser.add_argument("--hosts", type=int, default=1, help="helper processes (1)")
    parser.add_argument(
        "-l", "--listen", metavar="ENDPOINT", help="the pool's endpoint (default: a free port)"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.batch_sizes = args.batch_sizes or list(BATCH_SIZES)
    logging.basicConfig(level=logging.WARNING)
    endpoint = args.listen or free_endpoint()
    items = genome_items(args.evaluations)
    runs: list[ScaleRun] = []
    with (
        peer_session(endpoint) as session,
        zero_cost_workers(endpoint, args.workers, args.hosts) as served,
    ):
        pool = WorkerPool(session, ENGINE, timeout_s=60)
        try:
            t0 = time.perf_counter()
            if not pool.wait_for_workers(args.workers, 60):
                print(f"only {pool.alive()} of {args.workers} workers joined", file=sys.stderr)
                return 1
            joined = time.perf_counter() - t0
            run_pass(pool, items[:1000], 0)  # warm up
            for _ in range(args.repeats):
                for size in args.batch_sizes:
                    runs.append(run_pass(pool, items, size))
            idle_cpu = time.process_time()
            time.sleep(1.0)
            idle_cpu = time.process_time() - idle_cpu
        finally:
            pool.close()
    worker_cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    passes = 1 + len(runs)
    print(
        f"{args.workers} zero-cost workers in {args.hosts} helper process(es), real Zenoh "
        f"over TCP on loopback; joined in {joined:.2f} s; {args.evaluations} evaluations a pass"
    )
    print(
        f"  {'batch':>5} {'batches':>7} {'wall s':>7} {'ms/eval':>8} {'pool cpu s':>10} "
        f"{'results':>7} {'lost':>4} {'dup':>4} {'wrong':>5} {'resent':>6} {'workers':>7}"
    )
    for r in runs:
        print(
            f"  {r.batch_size:>5} {r.batches:>7} {r.wall_s:>7.3f} {r.overhead_ms:>8.3f} "
            f"{r.pool_cpu_s:>10.2f} {r.results:>7} {r.lost:>4} {r.duplicated:>4} "
            f"{r.mismatched:>5} {r.redispatched:>6} {r.workers_used:>7}"
        )
    expected = args.evaluations * len(runs) + min(1000, args.evaluations)
    print(
        f"  workers served {served.items} items in {served.batches} batches over {passes} passes "
        f"({expected} expected); their processes used "
        f"{worker_cpu.ru_utime + worker_cpu.ru_stime:.2f} s CPU"
    )
    print(f"  idle pool with {args.workers} workers: {idle_cpu * 1000:.0f} ms CPU in 1 s")
    size = next((r.batch_size for r in runs if args.batch_sizes[0] == 0), runs[0].batch_size)
    codec = codec_us(size)
    print(
        f"  message codec at batch {size}, per item: "
        + ", ".join(f"{k} {v:.1f} us" for k, v in codec.items())
    )
    cluster_report(max(r.overhead_ms for r in runs) / 1000)  # the dearest batch size
    ok = served.items == expected and all(
        r.results == r.evaluations and not (r.lost or r.duplicated or r.mismatched) for r in runs
    )
    if not ok:
        print("FAILED: items lost, duplicated, mismatched or served twice", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
