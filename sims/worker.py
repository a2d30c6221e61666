"""``dualsim-worker``: serve one engine's evaluator over Zenoh.

Declares a liveliness token ``dualsim/worker/<role>/<engine>/<id>`` (the role: the pool
it serves, evolution's primary one or the gate's validation one) and a queryable
``.../eval``. Queries are handed from Zenoh's callback to one evaluation
thread through a queue (a blocking callback would hold up every later
query), answered in arrival order, each with an ``episodes`` reply or an
``error`` reply. Garbage gets an error reply; the worker keeps serving. A request
whose physics steps (items x episode / time step) exceed ``--max-steps`` is refused
before any is simulated, so no single request can hold a worker for hours.
"""

from __future__ import annotations

import argparse
import logging
import os
import socket
import sys
import threading
import time
from collections.abc import Sequence

import zenoh

from models.errors import InputError
from models.task.settings import SimSettings, default_settings
from models.vocab import ENGINES, WORKER_ROLES, WorkerRole
from models.wire.codec import MessageError
from models.wire.evaluation import (
    MAX_REQUEST_STEPS,
    EvalReply,
    EvalRequest,
    clip,
    encode_error,
    request_steps,
)
from models.wire.keys import WORKER_EVAL, WORKER_TOKEN
from runtime.cli import run_command
from runtime.inbox import Inbox
from runtime.logs import setup_logging
from runtime.process import add_exit_with_parent, stop_event
from runtime.sockets import announce
from runtime.zenoh_cli import add_zenoh_arguments, zenoh_options
from sims.task.evaluator import Evaluator

PROG = "dualsim-worker"

log = logging.getLogger("worker")


class EvalService:
    """Keeps one evaluator per settings loaded (the last two used) and answers batches."""

    def __init__(
        self, engine: str, worker_id: str, keep: int = 2, max_steps: int = MAX_REQUEST_STEPS
    ) -> None:
        self.engine = engine
        self.worker_id = worker_id
        self.max_steps = max_steps
        self._keep = keep
        self._evaluators: dict[str, Evaluator] = {}
        self.served = 0

    def evaluator(self, settings: SimSettings) -> Evaluator:
        sid = settings.settings_id()
        if sid not in self._evaluators:
            if len(self._evaluators) >= self._keep:
                oldest = next(iter(self._evaluators))
                self._evaluators.pop(oldest).close()
            log.info("loading %s world for settings %s", self.engine, sid)
            self._evaluators[sid] = Evaluator(self.engine, settings)
        return self._evaluators[sid]

    def handle(self, payload: bytes | None) -> tuple[bool, bytes]:
        """(ok, reply payload) for one query payload; never raises."""
        try:
            request = EvalRequest.decode(payload)
            if request.engine != self.engine:
                raise MessageError(f"this worker runs {self.engine}, not {request.engine}")
            st = request.settings
            steps = request_steps(st, request.items)
            if steps > self.max_steps:
                raise MessageError(
                    f"the request needs {steps:,} physics steps ({len(request.items)} items of "
                    f"{st.episode_s:g} s or more at {st.timestep:g} s), more than this worker's "
                    f"--max-steps {self.max_steps:,}: send smaller batches"
                )
            ev = self.evaluator(request.settings)
            episodes = tuple(
                (
                    item.id,
                    ev.evaluate(
                        item.resolve(),
                        item.scenario or request.scenario,
                        item.speed,
                        item.settle_s,
                    ),
                )
                for item in request.items
            )
        except InputError as exc:
            log.warning("refused a request: %s", clip(str(exc)))
            return False, encode_error(str(exc))
        except Exception as exc:  # a simulator failure must not end the worker
            log.exception("evaluation failed")
            return False, encode_error(f"evaluation failed: {type(exc).__name__}: {exc}")
        self.served += len(episodes)
        return True, EvalReply(request.batch, self.worker_id, episodes).encode()

    def close(self) -> None:
        for ev in self._evaluators.values():
            ev.close()
        self._evaluators.clear()


def serve(
    session: zenoh.Session,
    service: EvalService,
    stop: threading.Event,
    roles: Sequence[str] = (WorkerRole.PRIMARY,),
) -> None:
    """Serve each of ``roles``' pools (a token and a queryable each) from one queue."""
    inbox = Inbox(session, "worker")
    tokens = []
    for role in dict.fromkeys(roles):
        fields = {"role": role, "engine": service.engine, "worker": service.worker_id}
        key = WORKER_EVAL.build(**fields)
        inbox.add(key, service.handle, reply_on=key)
        tokens.append(session.liveliness().declare_token(WORKER_TOKEN.build(**fields)))
        log.info("serving %s as %s", key, service.worker_id)
    try:
        inbox.run(stop)
    finally:
        for token in tokens:
            token.undeclare()
        inbox.close()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-worker",
        description=(
            "Serve kick-trial evaluations of one physics engine over Zenoh, for the evolver's "
            "pool. Run one per core; they may join and leave at any time."
        ),
    )
    parser.add_argument("--engine", choices=ENGINES, required=True, help="physics engine to serve")
    parser.add_argument(
        "--role",
        action="append",
        choices=WORKER_ROLES,
        help="a pool to serve: evolution's (primary, the default) or the gate's validation "
        "(repeatable: a worker given both serves both)",
    )
    parser.add_argument("--id", help="worker id (default: <host>-<pid>)")
    add_exit_with_parent(parser)
    parser.add_argument(
        "--max-steps",
        type=int,
        default=MAX_REQUEST_STEPS,
        help=f"refuse a request of more physics steps than this ({MAX_REQUEST_STEPS:,})",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    add_zenoh_arguments(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("worker", args.verbose)
    worker_id = args.id or f"{socket.gethostname()}-{os.getpid()}"
    stop = stop_event(args.exit_with_parent)
    return run_command(PROG, lambda: work(args, worker_id, stop))


def work(args: argparse.Namespace, worker_id: str, stop: threading.Event) -> int:
    config = zenoh_options(args).apply(zenoh.Config)
    if args.max_steps < 1:
        raise InputError(f"--max-steps must be at least 1, got {args.max_steps}")
    service = EvalService(args.engine, worker_id, max_steps=args.max_steps)
    service.evaluator(default_settings(args.engine))  # load the world before announcing
    started = time.monotonic()
    with zenoh.open(config) as session:
        announce(log, f"worker {worker_id}")
        try:
            serve(session, service, stop, args.role or [WorkerRole.PRIMARY])
        finally:
            service.close()
    log.info("stopped after %d evaluations in %.0f s", service.served, time.monotonic() - started)
    return 0


if __name__ == "__main__":
    sys.exit(main())
