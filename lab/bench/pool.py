"""``dualsim-lab bench pool``: the pool's cost and scaling, measured side by side.

The same genomes (PyBullet, default settings) are evaluated through the
Zenoh pool with one local worker and with two, in alternating passes so both
see the same machine load. The pool's overhead is the pool's wall time over
the worker's own in-process simulation time for the same batches, measured
in the same pass. Then a short evolution (population 120) runs on two local
workers and its measured rate is projected to the paper's 120 x 500. Last,
the same short evolution runs with the gate off and on (every generation's
best validated in MuJoCo by one more local worker), alternating, to show what
validation costs the primary engine.
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np
import zenoh

from evolver.gate.service import Gate
from evolver.pool.local import LocalWorkers
from evolver.pool.scheduler import WorkerPool
from evolver.search.evolution import NOMINAL, Evolution
from evolver.store import RunStore
from models.motion import genome
from models.runconfig import RunConfig
from models.task.settings import default_settings
from models.vocab import Engine
from models.wire.evaluation import EvalItem
from runtime.cli import renamed

ENDPOINT = "tcp/127.0.0.1:7460"


def _session(endpoint: str) -> zenoh.Session:
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("listen/endpoints", f'["{endpoint}"]')
    config.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(config)


def _timed(pool: WorkerPool, items: list[EvalItem]) -> tuple[float, float]:
    """(wall time, the workers' own simulation time) for evaluating ``items``."""
    sim = [0.0]
    t0 = time.perf_counter()
    pool.evaluate(
        items,
        default_settings(Engine.BULLET),
        NOMINAL,
        0,
        lambda b: sim.__setitem__(0, sim[0] + sum(e.wall_s for _, e in b.episodes)),
    )
    return time.perf_counter() - t0, sim[0]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-lab bench pool", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--random", type=int, default=96, metavar="N", help="random genomes per pass (default 96)"
    )
    renamed(parser, "--genomes", "--random N", "random genomes, as bench evaluators says")
    parser.add_argument(
        "--repeats", type=int, default=2, metavar="N", help="alternating passes (default 2)"
    )
    parser.add_argument("--generations", type=int, default=3, help="short evolution (default 3)")
    parser.add_argument(
        "-l", "--listen", default=ENDPOINT, metavar="ENDPOINT", help=f"own endpoint ({ENDPOINT})"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    rng = np.random.default_rng(0)
    hexes = [genome.to_hex(rng.integers(0, 2, genome.N_BITS)) for _ in range(args.random)]
    items = [EvalItem(i, genome=h) for i, h in enumerate(hexes)]
    wall = {"pool, 1 worker": 0.0, "pool, 2 workers": 0.0}
    one_worker_sim = 0.0
    with TemporaryDirectory() as tmp, _session(args.listen) as session:
        log = Path(tmp) / "workers.log"
        pool = WorkerPool(session, Engine.BULLET, timeout_s=120)
        with LocalWorkers(1, Engine.BULLET, args.listen, log, "bench-a"):
            pool.wait_for_workers(1, 60)
            _timed(pool, items[:2])  # warm up
            for rep in range(args.repeats):
                w, s = _timed(pool, items)
                wall["pool, 1 worker"] += w
                one_worker_sim += s
                with LocalWorkers(1, Engine.BULLET, args.listen, log, f"bench-b{rep}"):
                    pool.wait_for_workers(2, 60)
                    _timed(pool, items[:2])
                    wall["pool, 2 workers"] += _timed(pool, items)[0]
                deadline = time.monotonic() + 10
                while pool.alive() > 1 and time.monotonic() < deadline:
                    time.sleep(0.05)
        n = args.random * args.repeats
        print(f"{args.random} random genomes x {args.repeats} passes, PyBullet, default settings")
        for name, t in wall.items():
            print(f"  {name:<16} {n / t:6.2f} eval/s  ({t:6.2f} s)")
        print(
            f"  worker's own in-process simulation time {one_worker_sim:.2f} s; pool + Zenoh "
            f"overhead on it: {wall['pool, 1 worker'] / one_worker_sim - 1:+.1%}"
        )
        print(f"  2 workers vs 1: {wall['pool, 1 worker'] / wall['pool, 2 workers']:.2f}x")

        config = RunConfig(population=120, generations=args.generations, engine=Engine.BULLET)
        with (
            RunStore(Path(tmp) / "bench.db") as store,
            LocalWorkers(2, Engine.BULLET, args.listen, log, "bench-run"),
        ):
            pool.wait_for_workers(2, 60)
            t0 = time.perf_counter()
            Evolution(config, store, pool, "bench", [], threading.Event()).run()
            run_s = time.perf_counter() - t0
            simulated = sum(g.evaluations for g in store.generations())
        pool.close()
        print(
            f"short evolution: 120 x {args.generations} on 2 workers, {simulated} simulated in "
            f"{run_s:.1f} s = {simulated / run_s:.2f} eval/s; paper scale (120 x 500) at this "
            f"rate: {500 * run_s / args.generations / 3600:.2f} h (early generations fall sooner "
            "than evolved ones: dualsim-lab bench evaluators projects an evolved population)"
        )
        validation_cost(session, args.listen, log, Path(tmp), args.generations)
    return 0


def validation_cost(
    session: zenoh.Session, endpoint: str, log: Path, tmp: Path, generations: int
) -> None:
    """Primary eval/s of a short evolution with the gate off, then on, twice each."""
    rates: dict[str, list[float]] = {"gate off": [], "gate on": []}
    with (
        LocalWorkers(2, Engine.BULLET, endpoint, log, "cost-p"),
        LocalWorkers(1, Engine.MUJOCO, endpoint, log, "cost-v"),
    ):
        pool = WorkerPool(session, Engine.BULLET, timeout_s=120)
        validators: dict[str, WorkerPool] = {
            Engine.MUJOCO: WorkerPool(session, Engine.MUJOCO, timeout_s=120)
        }
        pool.wait_for_workers(2, 60)
        validators[Engine.MUJOCO].wait_for_workers(1, 60)
        for rep in range(2):
            for name, threshold in (("gate off", 1e9), ("gate on", 0.0)):
                config = RunConfig(
                    population=120, generations=generations, engine=Engine.BULLET, seed=rep
                )
                config = config.with_overrides(gate=replace(config.gate, threshold=threshold))
                with RunStore(tmp / f"cost-{name[-3:].strip()}-{rep}.db") as store:
                    gate = Gate(store, config, "cost", b"k" * 32, validators)
                    gate.start()
                    t0 = time.perf_counter()
                    Evolution(config, store, pool, "cost", [gate.consider], threading.Event()).run()
                    wall = time.perf_counter() - t0
                    rates[name].append(sum(g.evaluations for g in store.generations()) / wall)
                    gate.drain(120)
                    gate.close()
        for p in (pool, *validators.values()):
            p.close()
    off, on = (sum(v) / len(v) for v in rates.values())
    speeds = ", ".join(f"{s:g}" for s in RunConfig().gate.speeds)
    print(
        f"validation cost (every candidate at speeds {speeds}): primary {off:.2f} eval/s with "
        f"the gate off, {on:.2f} with it on ({on / off - 1:+.1%}); validation has 1 of 3 local "
        f"workers ({-1 / 3:+.1%} if it took its full share)"
    )


if __name__ == "__main__":
    sys.exit(main())
