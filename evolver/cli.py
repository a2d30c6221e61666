"""``dualsim-evolver run``: the headless evolution daemon."""

from __future__ import annotations

import argparse
import logging
import os
import secrets
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from itertools import zip_longest
from pathlib import Path

import zenoh

from evolver.daemon import Daemon
from evolver.pool.scheduler import PoolError
from evolver.progress_bar import ConsoleProgress
from evolver.search.evolution import Evolution
from evolver.store import RunRecord, RunStore
from evolver.store_access import exclusive
from models.errors import InputError
from models.gate.tickets import load_or_create_key
from models.runconfig import SEARCHES, RunConfig, differences
from models.vocab import ENGINES, RunState
from models.wire.keys import RUN_PROGRESS
from models.wire.telemetry import Progress
from runtime.cli import renamed, run_command
from runtime.logs import setup_logging
from runtime.process import stop_event
from runtime.sockets import announce
from runtime.zenoh_cli import DEFAULT_ENDPOINT, add_zenoh_arguments, zenoh_options

PROG = "dualsim-evolver"
log = logging.getLogger("evolver")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Evolve NAO kicks with the paper's GA over a Zenoh pool of simulator workers.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser(
        "run",
        help="start a run, or --resume one",
        description=(
            "Start a run in a new SQLite file, or continue the run in it with --resume. The run "
            "file (TOML) sets every number; flags override it; defaults are the paper's "
            "(population 120, 500 generations, tournament 3, crossover 0.2, mutation 0.01/bit, "
            "elitism 1). Progress goes to stderr and to Zenoh."
        ),
    )
    run.add_argument("--db", type=Path, required=True, help="SQLite run store")
    run.add_argument(
        "--run-file",
        type=Path,
        metavar="FILE",
        help="the run file (TOML): every number of the run; flags below override it",
    )
    run.add_argument("--resume", action="store_true", help="continue the run in --db")
    run.add_argument("--population", type=int, help="population size (paper: 120)")
    run.add_argument("--generations", type=int, help="generations (paper: 500)")
    run.add_argument("--seed", type=int, help="random seed (default 0)")
    run.add_argument("--engine", choices=ENGINES, help="primary engine (default bullet)")
    run.add_argument(
        "--search",
        choices=SEARCHES,
        help="what breeds each generation: the paper's GA (default) or MAP-Elites over the "
        "repertoire's grid",
    )
    run.add_argument(
        "--local-workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="start N workers on this machine (default: one per core; 0 for none)",
    )
    run.add_argument("--run-id", help="run id for the Zenoh keys (default: generated)")
    run.add_argument(
        "--worker-zenoh-config",
        type=Path,
        metavar="FILE",
        help="Zenoh config for the local workers (a deployment's worker.json5); "
        "default: they connect to this evolver's endpoint",
    )
    run.add_argument(
        "--gate-threshold",
        type=float,
        metavar="F",
        help="primary fitness that makes a generation's best a candidate",
    )
    run.add_argument(
        "--ticket-key",
        type=Path,
        help="execution ticket key (default: <db>.ticket-key, created with mode 0600)",
    )
    run.add_argument(
        "--serve",
        action="store_true",
        help="after the run, keep serving status and the gate until interrupted",
    )
    run.add_argument(
        "--validation-timeout",
        type=float,
        default=600.0,
        metavar="S",
        help="how long to wait for the last candidates' validation (default 600)",
    )
    run.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    add_zenoh_arguments(run, listen=True, old_config=False)
    renamed(run, "--config", "--run-file", "the Zenoh config is -c/--zenoh-config")
    return parser


def _config(args: argparse.Namespace, base: RunConfig | None = None) -> RunConfig:
    """The run file (or ``base``) with the flags given on the command line over it."""
    base = RunConfig.load(args.run_file) if args.run_file else (base or RunConfig())
    config = base.with_overrides(
        population=args.population,
        generations=args.generations,
        seed=args.seed,
        engine=args.engine,
        search=args.search,
    )
    if args.gate_threshold is not None:
        config = config.with_overrides(gate=replace(config.gate, threshold=args.gate_threshold))
    return config


def _physics_changes(store: RunStore, record: RunRecord, config: RunConfig) -> list[str]:
    """What this dualsim would play the stored run's evolution in differently: the primary
    engine's settings, or the worlds every genome plays in (when the store kept them)."""
    out = []
    here = config.sim_settings().settings_id()
    if record.settings_id != here:
        out.append(f"the primary engine's settings (id {record.settings_id} there, {here} here)")
    began = store.evolution_worlds()
    ours = config.evolution_world_ids()
    if began is not None and began != ours:
        differ = sum(a != b for a, b in zip_longest(began, ours))
        out.append(f"evolution's worlds ({differ} of {len(ours)} differ)")
    return out


def _open_run(args: argparse.Namespace, store: RunStore) -> tuple[str, RunConfig]:
    record = store.run()
    given = args.run_file is not None or any(
        getattr(args, k) is not None
        for k in ("population", "generations", "seed", "engine", "search", "gate_threshold")
    )
    if args.resume:
        if record is None:
            raise InputError(f"{args.db} holds no run to resume")
        stored = RunConfig.from_dict(record.config)
        changed = _physics_changes(store, record, stored)
        if changed and record.state != RunState.FINISHED:
            raise InputError(
                f"{args.db} holds run {record.id}, begun by a dualsim whose physics differ from "
                f"this one's: {'; '.join(changed)}. Resumed here, it would go on in other worlds "
                "than it began in; resume it with the dualsim that began it, or start a new run"
            )
        if given:
            wanted = _config(args, stored)
            diff = differences(stored.to_file_dict(), wanted.to_file_dict())
            if diff:
                raise InputError(
                    f"{args.db} holds run {record.id} with another config: {'; '.join(diff)}"
                )
        return record.id, stored
    if record is not None:
        raise InputError(f"{args.db} already holds run {record.id}; use --resume or another --db")
    config = _config(args)
    run_id = args.run_id or time.strftime("run-%Y%m%d-%H%M%S-") + secrets.token_hex(2)
    RUN_PROGRESS.build(run=run_id)  # the id must be a valid key chunk
    settings = config.sim_settings()
    store.create_run(
        run_id,
        config.to_file_dict(),
        config.config_id(),
        settings.to_dict(),
        settings.settings_id(),
        config.evolution_world_ids(),
    )
    return run_id, config


def _history(store: RunStore, run_id: str, generations: int) -> list[Progress]:
    return [Progress.of(run_id, generations, g) for g in store.generations()]


def run(args: argparse.Namespace) -> int:
    stop = stop_event()
    options = zenoh_options(args)
    if args.resume and not args.db.exists():
        raise InputError(f"{args.db}: no such file to resume")
    if not args.resume:
        _config(args)  # a bad run file or flag is refused before any file is created
    key = load_or_create_key(args.ticket_key or args.db.with_name(args.db.name + ".ticket-key"))
    with exclusive(args.db), RunStore(args.db) as store:
        run_id, config = _open_run(args, store)
        record = store.run()  # _open_run made sure there is one
        finished = record is not None and record.state == RunState.FINISHED
        if finished and not args.serve:
            log.info("run %s in %s is already finished", run_id, args.db)
            return 0
        try:
            session = zenoh.open(options.apply(zenoh.Config))
        except zenoh.ZError as exc:
            raise InputError(
                f"cannot open the Zenoh session ({exc}); is another evolver "
                "listening there? choose an endpoint with -l"
            ) from None
        announce(log, "the evolver")
        with (
            session,
            Daemon(
                session,
                store,
                config,
                run_id,
                endpoint=(args.listen or [DEFAULT_ENDPOINT])[0],
                local_workers=0 if finished else args.local_workers,
                key=key,
                history=_history(store, run_id, config.generations),
                log_path=args.db.with_name(args.db.name + ".workers.log"),
                worker_config=args.worker_zenoh_config,
            ) as daemon,
        ):
            log.info(
                "run %s: %s primary, %s, population %d, %d generations; store %s",
                run_id,
                config.engine,
                config.search,
                config.population,
                config.generations,
                args.db,
            )
            state = RunState.FINISHED
            if not finished:
                hooks: list[Callable[[Progress], None]] = [
                    daemon.telemetry.publish,
                    daemon.gate.consider,
                    ConsoleProgress(),
                ]
                try:
                    state = Evolution(config, store, daemon.pool, run_id, hooks, stop).run()
                except PoolError:
                    store.set_state(RunState.FAILED)
                    daemon.telemetry.set_state(RunState.FAILED)
                    raise
                store.set_state(state)
                daemon.telemetry.set_state(state)
                log.info("run %s %s", run_id, state)
            if state == RunState.FINISHED:
                daemon.gate.offer_elites()
                if not finished and not daemon.gate.drain(timeout=args.validation_timeout):
                    log.warning(
                        "validation still running after %.0f s; stopping (what waits is "
                        "validated when the run is served again: --resume --serve)",
                        args.validation_timeout,
                    )
            if args.serve and state == RunState.FINISHED:
                log.info("serving status and the gate until interrupted")
                stop.wait()
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("evolver", args.verbose)
    return run_command(PROG, lambda: run(args), failures=(PoolError,))


if __name__ == "__main__":
    sys.exit(main())
