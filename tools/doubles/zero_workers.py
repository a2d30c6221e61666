"""Zero-cost workers: a test double for the simulator that speaks the real worker protocol.

Each worker is its own Zenoh session: it declares the liveliness token
``dualsim/worker/primary/<engine>/<id>`` and the queryable ``.../eval``, decodes every
request as ``dualsim-worker`` does (:class:`~models.wire.evaluation.EvalRequest`, fully
checked) and replies at once with an :class:`~models.wire.evaluation.EvalReply` holding one
synthetic episode per item, nothing simulated. The episode's ``fitness`` is the
item's id, so a reply mapped to the wrong item shows. Many of them share one
process (``python -m tools.doubles.zero_workers``), so the pool's own cost can be measured
with dozens of workers on a small machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading

import zenoh

from models.errors import InputError
from models.task.episode import Episode
from models.vocab import ENGINES, Engine, WorkerRole
from models.wire.evaluation import EvalReply, EvalRequest, encode_error
from models.wire.keys import WORKER_EVAL, WORKER_TOKEN
from runtime.inbox import answer


def synthetic_episode(engine: str, item_id: int) -> Episode:
    """What a zero-cost engine "measures": the robot stood, the ball stayed, fitness = id."""
    return Episode(engine, float(item_id), 0.0, False, "", 0.0, 0.0, 0.0, 0, 0.0)


class ZeroCostWorker:
    """One worker on its own session; replies from Zenoh's callback, which never waits."""

    def __init__(self, config: zenoh.Config, engine: str, worker_id: str) -> None:
        self.engine, self.id = engine, worker_id
        self.batches = self.items = 0
        self._lock = threading.Lock()
        fields = {"role": WorkerRole.PRIMARY, "engine": engine, "worker": worker_id}
        self._key = WORKER_EVAL.build(**fields)
        self._session = zenoh.open(config)
        self._queryable = self._session.declare_queryable(self._key, self._on_query)
        self._token = self._session.liveliness().declare_token(WORKER_TOKEN.build(**fields))

    def handle(self, payload: bytes | None) -> tuple[bool, bytes]:
        """(ok, reply payload) for one eval query, like ``dualsim-worker``; never raises."""
        try:
            request = EvalRequest.decode(payload)
            if request.engine != self.engine:
                raise InputError(f"this worker runs {self.engine}, not {request.engine}")
        except InputError as exc:
            return False, encode_error(str(exc))
        episodes = tuple((i.id, synthetic_episode(self.engine, i.id)) for i in request.items)
        with self._lock:
            self.batches += 1
            self.items += len(episodes)
        return True, EvalReply(request.batch, self.id, episodes).encode()

    def _on_query(self, query: zenoh.Query) -> None:
        """Answered in Zenoh's callback: nothing is simulated, so it never blocks."""
        answer(query, self.handle, self._key)

    def close(self) -> None:
        self._token.undeclare()
        self._queryable.undeclare()
        self._session.close()


def client_config(endpoint: str) -> zenoh.Config:
    """A client session of the pool's peer at ``endpoint`` (clients do not mesh with
    each other, as peers would)."""
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    return config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m tools.doubles.zero_workers", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("-n", "--workers", type=int, required=True, help="workers to start")
    parser.add_argument("-e", "--connect", required=True, metavar="ENDPOINT", help="the pool's")
    parser.add_argument("--engine", choices=ENGINES, default=Engine.MUJOCO, help="engine to claim")
    parser.add_argument("--prefix", default="zero", help="worker ids are <prefix>-<n>")
    args = parser.parse_args(argv)
    workers: list[ZeroCostWorker] = []
    try:
        for n in range(args.workers):
            config = client_config(args.connect)
            workers.append(ZeroCostWorker(config, args.engine, f"{args.prefix}-{n}"))
        print("ready", flush=True)
        sys.stdin.read()  # serve until the parent closes our stdin (or dies)
    finally:
        for w in workers:
            w.close()
    print(
        json.dumps(
            {"batches": sum(w.batches for w in workers), "items": sum(w.items for w in workers)}
        ),
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
