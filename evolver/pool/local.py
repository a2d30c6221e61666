"""Local worker processes started by the evolver (``--local-workers N``).

They are ordinary ``dualsim-worker`` processes connected to the evolver's
endpoint; their logs go to a file beside the run store, and they stop when
the evolver does (even when it is killed: ``--exit-with-parent``).
"""

from __future__ import annotations

import contextlib
import logging
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import zenoh

from evolver.pool.scheduler import WorkerPool
from models.vocab import WorkerRole
from runtime.process import child_env

log = logging.getLogger("evolver.local")


class WorkerStartError(RuntimeError):
    """Local workers did not come up."""


class LocalWorkers:
    def __init__(
        self,
        count: int,
        engine: str,
        endpoint: str,
        log_path: Path,
        prefix: str,
        zenoh_config: Path | None = None,
        roles: tuple[str, ...] = (WorkerRole.PRIMARY,),
    ) -> None:
        """Workers serving the pools of ``roles`` connect to ``endpoint``, or use
        ``zenoh_config`` (a deployment's worker.json5) when given."""
        self.count = count
        self.engine = engine
        self.roles = roles
        self.zenoh_args = ["-c", str(zenoh_config)] if zenoh_config else ["-e", endpoint]
        self.log_path = log_path
        self.prefix = prefix
        self._procs: list[subprocess.Popen] = []
        self._log: IO[bytes] | None = None

    def start(self) -> None:
        if not self.count:
            return
        self._log = open(self.log_path, "ab")  # noqa: SIM115 (closed in stop)
        for i in range(self.count):
            cmd = [
                sys.executable,
                "-m",
                "sims.worker",
                "--engine",
                self.engine,
                *(arg for role in self.roles for arg in ("--role", role)),
                "--id",
                f"{self.prefix}-{i}",
                "--exit-with-parent",
                *self.zenoh_args,
            ]
            self._procs.append(
                subprocess.Popen(
                    cmd,
                    stdin=subprocess.DEVNULL,
                    stdout=self._log,
                    stderr=self._log,
                    env=child_env(),
                )
            )
        log.info(
            "started %d local %s workers %s-* (log: %s)",
            self.count,
            self.engine,
            self.prefix,
            self.log_path,
        )

    def stop(self, timeout: float = 5.0) -> None:
        for p in self._procs:
            if p.poll() is None:
                p.terminate()
        for p in self._procs:
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self._procs.clear()
        if self._log is not None:
            self._log.close()
            self._log = None

    def __enter__(self) -> LocalWorkers:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


@contextlib.contextmanager
def local_pools(
    session: zenoh.Session,
    engines: list[str],
    endpoint: str,
    workers: int,
    log_path: Path,
    prefix: str,
    timeout_s: float = 120.0,
) -> Iterator[dict[str, WorkerPool]]:
    """``workers`` local workers per engine and a pool over them, for one-off jobs
    (the study, an offline re-validation)."""
    with contextlib.ExitStack() as stack:
        for engine in dict.fromkeys(engines):
            stack.enter_context(
                LocalWorkers(workers, engine, endpoint, log_path, f"{prefix}-{engine}")
            )
        pools = {}  # closed before the workers stop: their end is not a worker leaving
        for engine in dict.fromkeys(engines):
            pools[engine] = WorkerPool(session, engine, timeout_s=timeout_s)
            stack.callback(pools[engine].close)
        for engine, pool in pools.items():
            if not pool.wait_for_workers(1, 120):
                raise WorkerStartError(f"no local {engine} worker started (see {log_path})")
        yield pools
