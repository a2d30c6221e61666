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
        self.session, self.run_id = session, run_id
        timeout, pipeline = config.pool.batch_timeout_s, config.pool.pipeline
        self.pool = WorkerPool(
            session,
            config.engine,
            timeout_s=timeout,
            pipeline=pipeline,
            label=f"{config.engine} primary",
        )
        self.callback(self.pool.close)
        self.enter_context(
            LocalWorkers(
                local_workers, config.engine, endpoint, log_path, f"{run_id}-local", worker_config
            )
        )
        validators: dict[str, WorkerPool] = {}
        for engine in dict.fromkeys(s.engine for s in config.gate.stages):
            validators[engine] = WorkerPool(
                session, engine, timeout_s=timeout, pipeline=pipeline, label=f"{engine} validation"
            )
            self.callback(validators[engine].close)
            self.enter_context(
                LocalWorkers(
                    config.gate.validator_workers,
                    engine,
                    endpoint,
                    log_path,
                    f"{run_id}-validate-{engine}",
                    worker_config,
                )
            )
        self._validators = validators
        settings = config.sim_settings().to_dict()
        self._validators = validators
        settings = config.sim_settings().to_dict()
        self.telemetry = Telemetry(
            session, run_id, config.to_dict(), settings, self.workers, history
        )
        self.callback(self.telemetry.close)
        self.gate = Gate(store, config, run_id, key, validators, self._publish_candidate)
        self.callback(self.gate.close)
        self.gate.start()
        self.api = GateAPI(session, run_id, self.gate)
        self.callback(self.api.close)
        self.outcomes = OutcomeListener(session, self.gate)
        self.callback(self.outcomes.close)

    def workers(self) -> list[dict]:
        """Every pool's workers, each tagged with what it is used for."""
        rows = [dict(w, role="primary") for w in self.pool.workers()]
        for engine, pool in self._validators.items():
            rows += [dict(w, role=f"validation ({engine})") for w in pool.workers()]
        return rows

    def _publish_candidate(self, view: CandidateView) -> None:
        key = RUN_CANDIDATE.build(run=self.run_id, candidate=view.id)
        self.session.put(key, view.encode(), congestion_control=zenoh.CongestionControl.BLOCK)
