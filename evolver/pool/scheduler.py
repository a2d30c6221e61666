"""The evaluation pool: every worker Zenoh can reach, found by its liveliness token.

Work is cut into batches; each live worker has ``pipeline`` dispatcher threads,
so its next batch is already queued when it finishes one. A batch that gets no
good reply (the worker vanished, stalled past the deadline, replied with an
error or with garbage) goes back to the front of the queue for any worker; a
worker that failed rests before it gets more. A batch counts once: the first
good reply wins, later ones are ignored. So work is never lost or counted twice.
"""

from __future__ import annotations

import collections
import itertools
import logging
import threading
import time
from dataclasses import dataclass, field

import zenoh

from models.errors import InputError
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.task.settings import SimSettings
from models.vocab import WorkerRole
from models.wire.evaluation import (
    MAX_REQUEST_STEPS,
    EvalItem,
    EvalReply,
    EvalRequest,
    decode_error,
    item_steps,
)
from models.wire.keys import WORKER_EVAL, WORKER_TOKEN

log = logging.getLogger("evolver.pool")

#: A batch that failed this often (on any workers) stops the run with an error.
MAX_ATTEMPTS = 8


def auto_batch_size(items: int, workers: int) -> int:
    """About 32 batches per worker: small enough that no worker idles long at the end of a
    generation (episodes vary from 0.1 to 20 s), large enough that a query's ~1 ms is nothing."""
    return max(1, -(-items // (32 * max(1, workers))))


class PoolError(RuntimeError):
    """Work that cannot be done: a batch failed on every try."""


class PoolStopped(RuntimeError):
    """The pool was closed while work was outstanding."""


@dataclass
class Batch:
    id: str
    items: tuple[EvalItem, ...]
    attempts: int = 0
    done: bool = False
    episodes: tuple[tuple[int, Episode], ...] = ()
    worker: str = ""
    errors: list[str] = field(default_factory=list)


@dataclass
class WorkerState:
    id: str
    alive: bool = True
    inflight: int = 0
    evaluations: int = 0
    #: Simulation time the worker reported (the sum of its episodes' wall time).
    busy_s: float = 0.0
    failures: int = 0
    rest_until: float = 0.0
    joined: float = field(default_factory=time.time)
    last_reply: float = 0.0

    def snapshot(self) -> dict[str, object]:
        host = self.id.rsplit("-", 1)[0] if "-" in self.id else self.id
        return {
            "id": self.id,
            "host": host,
            "alive": self.alive,
            "inflight": self.inflight,
            "evaluations": self.evaluations,
            "evals_per_s": self.evaluations / self.busy_s if self.busy_s else 0.0,
            "failures": self.failures,
        }


class WorkerPool:
    def __init__(
        self,
        session: zenoh.Session,
        engine: str,
        *,
        role: str = WorkerRole.PRIMARY,
        timeout_s: float = 60.0,
        pipeline: int = 2,
        rest_s: float = 1.0,
        label: str = "",
        max_request_steps: int = MAX_REQUEST_STEPS,
    ) -> None:
        """Every worker of ``engine`` serving ``role``; ``max_request_steps``: physics steps
        a batch may take (the workers' limit)."""
        self.engine = engine
        self.role = role
        self.label = label or engine
        self.max_request_steps = max_request_steps
        self._session = session
        self._timeout = timeout_s
        self._pipeline = pipeline
        self._rest = rest_s
        self._cond = threading.Condition()
        self._pending: collections.deque[Batch] = collections.deque()
        self._workers: dict[str, WorkerState] = {}
        self._finished: list[Batch] = []
        self._fatal: str | None = None
        self._closed = False
        self._ids = itertools.count()
        self._subscriber = session.liveliness().declare_subscriber(
            WORKER_TOKEN.wildcard(role=role, engine=engine), self._on_token, history=True
        )

    # --- membership ----------------------------------------------------------------

    def _on_token(self, sample: zenoh.Sample) -> None:
        try:
            worker = WORKER_TOKEN.parse(str(sample.key_expr))["worker"]
        except InputError:
            log.warning("ignoring liveliness token %s", sample.key_expr)
            return
        if sample.kind == zenoh.SampleKind.PUT:
            self._join(worker)
        else:
            self._leave(worker)

    def _join(self, worker: str) -> None:
        with self._cond:
            state = self._workers.get(worker)
            if state is not None and state.alive:
                return
            state = WorkerState(worker)
            self._workers[worker] = state
            self._cond.notify_all()
        log.info("worker %s joined the %s pool", worker, self.label)
        for _ in range(self._pipeline):
            threading.Thread(
                target=self._dispatch, args=(state,), daemon=True, name=f"pool-{worker}"
            ).start()

    def _leave(self, worker: str) -> None:
        with self._cond:
            state = self._workers.get(worker)
            if state is None or not state.alive:
                return
            state.alive = False
            self._cond.notify_all()
        log.warning("worker %s left the %s pool", worker, self.label)

    def workers(self) -> list[dict[str, object]]:
        with self._cond:
            return [w.snapshot() for w in self._workers.values()]

    def alive(self) -> int:
        with self._cond:
            return sum(w.alive for w in self._workers.values())

    def wait_for_workers(self, n: int, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        with self._cond:
            while sum(w.alive for w in self._workers.values()) < n:
                left = deadline - time.monotonic()
                if left <= 0 or self._closed:
                    return False
                self._cond.wait(left)
        return True

    # --- work ----------------------------------------------------------------------

    def evaluate(
        self,
        items: list[EvalItem],
        settings: SimSettings,
        scenario: Scenario,
        batch_size: int = 0,
        on_batch=None,
        stop: threading.Event | None = None,
    ) -> dict[int, tuple[Episode, str]]:
        """Evaluate every item somewhere in the pool; returns {item id: (episode, worker)}.

        ``on_batch(batch)`` is called in this thread as each batch completes (to store
        its episodes at once). Blocks until all are done; raises PoolError or PoolStopped.
        """
        if not items:
            return {}
        per_item, cap = max(item_steps(settings, i) for i in items), self.max_request_steps
        if per_item > cap:
            raise PoolError(
                f"one evaluation takes {per_item:,} physics steps ({settings.episode_s:g} s at "
                f"{settings.timestep:g} s, slowed and settled), more than a worker accepts "
                f"({cap:,})"
            )
        size = batch_size or auto_batch_size(len(items), self.alive())
        size = min(size, cap // per_item)  # no batch a worker would refuse
        batches = [
            Batch(f"b{next(self._ids)}", tuple(items[i : i + size]))
            for i in range(0, len(items), size)
        ]
        self._settings, self._scenario = settings, scenario
        with self._cond:
            self._pending.extend(batches)
            self._cond.notify_all()
        results: dict[int, tuple[Episode, str]] = {}
        remaining = len(batches)
        while remaining:
            with self._cond:
                while not self._finished and self._fatal is None and not self._closed:
                    if stop is not None and stop.is_set():
                        break
                    self._cond.wait(0.2)
                done, self._finished = self._finished, []
                fatal, closed = self._fatal, self._closed
            for batch in done:
                remaining -= 1
                for item_id, episode in batch.episodes:
                    results[item_id] = (episode, batch.worker)
                if on_batch is not None:
                    on_batch(batch)
            if fatal is not None:
                raise PoolError(fatal)
            if closed or (stop is not None and stop.is_set()):
                with self._cond:
                    for b in batches:
                        if b in self._pending:
                            self._pending.remove(b)
                raise PoolStopped("stopped with work outstanding")
        return results

    def _dispatch(self, state: WorkerState) -> None:
        key = WORKER_EVAL.build(role=self.role, engine=self.engine, worker=state.id)
        while True:
            with self._cond:
                while (
                    state.alive
                    and not self._closed
                    and (not self._pending or time.monotonic() < state.rest_until)
                ):
                    # Woken by new work, a leave or close; a resting worker also by its
                    # rest's end. No polling: 64 workers' dispatchers took a quarter of a core.
                    rest = state.rest_until - time.monotonic()
                    self._cond.wait(min(0.5, rest) if rest > 0 else 0.5)
                if not state.alive or self._closed:
                    return
                batch = self._pending.popleft()
                state.inflight += 1
                request = EvalRequest(
                    batch.id, self.engine, self._settings, self._scenario, batch.items
                )
            try:
                error = self._send(key, request, batch, state)
            except Exception as exc:  # a bug here must cost an attempt, not the batch
                log.exception("batch %s on %s", batch.id, state.id)
                error = f"internal error: {type(exc).__name__}: {exc}"
            with self._cond:
                state.inflight -= 1
                if error is None:
                    state.failures = 0
                    self._cond.notify_all()
                    continue
                state.failures += 1
                state.rest_until = time.monotonic() + min(
                    self._timeout, self._rest * state.failures
                )
                if batch.done:
                    continue
                batch.attempts += 1
                batch.errors.append(f"{state.id}: {error}")
                if batch.attempts >= MAX_ATTEMPTS:
                    self._fatal = (
                        f"batch {batch.id} failed {batch.attempts} times: {batch.errors[-3:]}"
                    )
                else:
                    self._pending.appendleft(batch)
                self._cond.notify_all()
            log.warning("batch %s on %s failed (%s); re-dispatching", batch.id, state.id, error)

    def _send(self, key: str, request: EvalRequest, batch: Batch, state: WorkerState) -> str | None:
        """One query; None on success, else why it failed."""
        payload, error = None, "no reply"
        try:
            replies = self._session.get(
                key,
                payload=request.encode(),
                timeout=self._timeout,
                congestion_control=zenoh.CongestionControl.BLOCK,
            )
            for reply in replies:
                if reply.ok is not None:
                    payload = reply.ok.payload.to_bytes()
                else:
                    error = f"error reply: {decode_error(reply.result.payload.to_bytes())}"
        except zenoh.ZError as exc:
            return f"query failed: {exc}"
        if payload is None:
            return error
        try:
            evaluated = EvalReply.decode(payload)
        except InputError as exc:
            return f"malformed reply: {exc}"
        wanted = sorted(i.id for i in batch.items)
        if evaluated.batch != batch.id or sorted(i for i, _ in evaluated.episodes) != wanted:
            return f"reply does not match batch {batch.id}"
        with self._cond:
            if batch.done:
                return None  # a late duplicate: the first good reply already counted
            batch.done = True
            batch.episodes = evaluated.episodes
            batch.worker = state.id
            state.evaluations += len(evaluated.episodes)
            state.busy_s += sum(e.wall_s for _, e in evaluated.episodes)
            state.last_reply = time.time()
            self._finished.append(batch)
            self._cond.notify_all()
        return None

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._subscriber.undeclare()
