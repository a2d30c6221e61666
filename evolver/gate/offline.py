"""A run's gate from a shell, with no evolver serving it: the gate over the store, the
store's owner lock held while a command writes it, and local workers for a command that
plays candidates (an offline revalidate; the lab's study, ablation and rejudge). Shared by
``dualsim-gate`` and ``dualsim-lab`` so both refuse a store an evolver holds the same way.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager
from pathlib import Path
from typing import TypeVar

import zenoh

from evolver.gate.service import Gate
from evolver.pool.local import local_pools
from evolver.pool.scheduler import WorkerPool
from evolver.store import RunStore
from evolver.store_access import StoreLocked, exclusive
from models.errors import InputError
from models.gate.tickets import load_or_create_key
from models.runconfig import RunConfig
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_GATE
from runtime.sockets import announce
from runtime.zenoh_cli import DEFAULT_ENDPOINT, free_endpoint, zenoh_options

T = TypeVar("T")
#: How long a command waits for a running evolver to answer before it acts on the store.
ASK_TIMEOUT_S = 3.0

#: ``pools_at(engines, workers, log_suffix)``: local workers per engine and a pool over
#: them, for as long as the context lasts; their log beside the store.
PoolsAt = Callable[[list[str], int, str], AbstractContextManager[dict[str, WorkerPool]]]


def offline_gate(
    store: RunStore,
    db: Path,
    ticket_key: Path | None = None,
    pools: dict[str, WorkerPool] | None = None,
) -> Gate:
    """The gate of the run in ``store`` (``db``), signing with its ticket key (default:
    ``<db>.ticket-key``, created if absent)."""
    record = store.run()
    if record is None:
        raise InputError(f"{db} holds no run")
    key = load_or_create_key(ticket_key or db.with_name(db.name + ".ticket-key"))
    return Gate(store, RunConfig.from_dict(record.config), record.id, key, pools or {})


def ask_evolver(
    session: zenoh.Session, run_id: str, verb: str, payload: bytes, decode: Callable[[bytes], T]
) -> tuple[bool, T | str] | None:
    """(True, the decoded answer) or (False, its refusal) from the evolver serving
    ``run_id`` on gate ``verb``; None if none answers."""
    key = RUN_GATE.build(run=run_id, verb=verb)
    for reply in session.get(key, payload=payload, timeout=ASK_TIMEOUT_S):
        if reply.ok is not None:
            return True, decode(reply.ok.payload.to_bytes())
        return False, decode_error(reply.result.payload.to_bytes())
    return None


@contextlib.contextmanager
def owned(db: Path, why: str) -> Iterator[None]:
    """Hold the store's owner lock (the one a running evolver holds, see
    :func:`evolver.store_access.exclusive`) while this command writes it; refuse if an evolver
    holds it: the store has one writer."""
    try:
        with exclusive(db):
            yield
    except StoreLocked as exc:
        raise InputError(
            f"{why}, and {exc}: it is the store's only writer, so nothing was written "
            "(ask it over Zenoh: is this command on its Zenoh network? see -e)"
        ) from None


@contextlib.contextmanager
def worker_session(
    args: argparse.Namespace, log: logging.Logger, what: str
) -> Iterator[tuple[zenoh.Session, PoolsAt]]:
    """A Zenoh session that reaches a running evolver (``-e``, default its endpoint) and
    that local workers of this command's own can reach (``-l``, default a free loopback
    port, so two such commands run side by side), with the ``pools_at`` that starts them."""
    local = args.listen[0] if args.listen else free_endpoint()
    args.connect = args.connect or ([] if args.zenoh_config else [DEFAULT_ENDPOINT])
    args.listen = args.listen or ([] if args.zenoh_config else [local])
    with zenoh.open(zenoh_options(args).apply(zenoh.Config)) as session:
        announce(log, what)

        def pools_at(
            engines: list[str], workers: int, suffix: str
        ) -> AbstractContextManager[dict[str, WorkerPool]]:
            log_path = args.db.with_name(args.db.name + suffix)
            return local_pools(session, engines, local, workers, log_path, args.command)

        yield session, pools_at
