"""Everything a running evolver holds open, started and stopped together: local workers,
the primary and validator pools, telemetry, the gate and its Zenoh verbs."""

from __future__ import annotations

import contextlib
import logging
from pathlib import Path

import zenoh

from evolver.gate.api import GateAPI
from evolver.gate.outcome_listener import OutcomeListener
from evolver.gate.service import Gate
from evolver.pool.local import LocalWorkers
from evolver.pool.scheduler import WorkerPool
from evolver.store import RunStore
from evolver.telemetry import Telemetry
from models.runconfig import RunConfig
from models.vocab import WorkerRole
from models.wire.candidates import CandidateView
from models.wire.keys import RUN_CANDIDATE
from models.wire.telemetry import Progress

log = logging.getLogger("evolver")


class Daemon(contextlib.ExitStack):
    def __init__(
        self,
        session: zenoh.Session,
        store: RunStore,
        config: RunConfig,
        run_id: str,
        *,
        endpoint: str,
        local_workers: int,
        key: bytes,
        history: list[Progress],
        log_path: Path,
        worker_config: Path | None = None,
    ) -> None:
        super().__init__()
        try:
            self.session, self.run_id = session, run_id
            settings = config.sim_settings().to_dict()

            # Every local worker starts before any pool and stops after every pool is closed,
            # so that the end of a run is not logged as workers leaving.
            primary, validation = WorkerRole.PRIMARY, WorkerRole.VALIDATION
            # Told to start no validator of its own, a stage on the primary's engine shares
            # the local primary workers: they serve both pools.
            share = config.gate.validator_workers == 0 and config.engine in config.gate.engines
            specs = [
                (
                    config.engine,
                    (primary, validation) if share else (primary,),
                    local_workers,
                    "local",
                )
            ] + [
                (e, (validation,), config.gate.validator_workers, f"validate-{e}")
                for e in config.gate.engines
            ]
            for engine, roles, local, suffix in specs:
                self.enter_context(
                    LocalWorkers(
                        local,
                        engine,
                        endpoint,
                        log_path,
                        f"{run_id}-{suffix}",
                        worker_config,
                        roles,
                    )
                )

            def pool(engine: str, role: WorkerRole) -> WorkerPool:
                """A pool of ``engine`` workers of ``role``, wherever they are; closed with the
                daemon."""
                made = WorkerPool(
                    session,
                    engine,
                    role=role,
                    timeout_s=config.pool.batch_timeout_s,
                    pipeline=config.pool.pipeline,
                    label=f"{engine} {role}",
                )
                self.callback(made.close)
                return made

            self.pool = pool(config.engine, primary)
            self._validators = {engine: pool(engine, validation) for engine in config.gate.engines}
            self.telemetry = Telemetry(
                session, run_id, config.to_dict(), settings, self.workers, history
            )
            self.callback(self.telemetry.close)
            self.gate = Gate(store, config, run_id, key, self._validators, self._publish_candidate)
            self.callback(self.gate.close)
            self.gate.start()
            self.api = GateAPI(session, run_id, self.gate)
            self.callback(self.api.close)
            self.outcomes = OutcomeListener(session, self.gate)
            self.callback(self.outcomes.close)
        except BaseException:
            self.close()  # what started before the failure: no worker outlives it
            raise

    def workers(self) -> list[dict]:
        """Every pool's workers, each tagged with what it is used for."""
        rows = [dict(w, role=WorkerRole.PRIMARY.value) for w in self.pool.workers()]
        for engine, pool in self._validators.items():
            rows += [dict(w, role=f"{WorkerRole.VALIDATION} ({engine})") for w in pool.workers()]
        return rows

    def _publish_candidate(self, view: CandidateView) -> None:
        key = RUN_CANDIDATE.build(run=self.run_id, candidate=view.id)
        self.session.put(key, view.encode(), congestion_control=zenoh.CongestionControl.BLOCK)
