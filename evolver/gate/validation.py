"""Validation: a candidate's motion played through the gate's chain of stages (each an
engine under its perturbations, or the transfer predictor) at every speed the gate
validates, on the validator pools; its trials and verdicts per speed stored as they are
decided. The gate service (:mod:`evolver.gate.service`) moves the candidate through its
life cycle around this and runs it in its own thread, so evolution never waits.
"""

from __future__ import annotations

import logging
import threading

from evolver.gate.predictor_stage import predictor_verdict
from evolver.gate.tables import Candidate, GateStore
from evolver.pool.scheduler import WorkerPool
from evolver.search.evolution import nominal_key
from evolver.store import RunStore
from models.gate.lifecycle import GateError
from models.gate.rules import classify
from models.gate.speeds import SpeedVerdict, summary
from models.motion.keyframes import Motion
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.vocab import StageKind, Verdict
from models.wire.evaluation import EvalItem

log = logging.getLogger("evolver.gate")


class Validation:
    """The stages of one run's gate, played on its validator pools (one per engine)."""

    def __init__(
        self,
        candidates: GateStore,
        store: RunStore,
        config: RunConfig,
        pools: dict[str, WorkerPool],
        stop: threading.Event,
    ) -> None:
        self.candidates, self._store, self.config = candidates, store, config
        self._pools, self._stop = pools, stop
        self._episode_s = config.sim_settings().episode_s

    def judge(self, c: Candidate, motion: Motion) -> tuple[Verdict, str]:
        """Every stage plays the motion at each speed still open: unperturbed (trial 0),
        then under K perturbations. A speed's verdict is the first stage's that is not
        ``validated`` (or ``validated`` after the last); the candidate's, returned with
        its reason, is the best over its speeds, so it can be approved only where it
        passed. Trials and verdicts per speed are stored as they are played."""
        gate, cid = self.config.gate, c.id
        primary = self.primary_kick(c)
        reference: dict[float, float] = {}
        nominal_dx: dict[float, float] = {}
        decided: dict[float, SpeedVerdict] = {}
        for index, stage in enumerate(gate.stages):
            speeds = [s for s in gate.speeds if s not in decided]
            if not speeds:
                break
            if stage.kind == StageKind.PREDICTOR:
                for speed in speeds:
                    decided[speed] = predictor_verdict(
                        self.candidates,
                        c,
                        speed,
                        stage,
                        f"stage {index + 1} (predictor)",
                        reference[speed],
                        nominal_dx[speed],
                    )
                    self.candidates.put_speed(cid, decided[speed])
                continue
            where = f"stage {index + 1} ({stage.engine})"
            scenarios = [Scenario()] + [
                stage.perturb.trial(cid, index, k) for k in range(1, gate.thresholds.trials + 1)
            ]
            played = self._trials(stage.engine, motion, scenarios, speeds)
            last = index + 1 == len(gate.stages)
            for speed, episodes in zip(speeds, played, strict=True):
                self.candidates.put_trials(
                    cid,
                    index,
                    speed,
                    stage.engine,
                    [(sc.to_dict(), e) for sc, e in zip(scenarios, episodes, strict=True)],
                )
                reference.setdefault(speed, self._reference(c, speed, episodes[0]))
                nominal_dx[speed] = episodes[0].ball_dx
                v = classify(
                    reference[speed],
                    episodes,
                    gate.thresholds,
                    episodes[0].ball_dx,
                    primary.get(speed),
                )
                if v.verdict != Verdict.VALIDATED or last:
                    decided[speed] = SpeedVerdict(
                        speed,
                        v.verdict,
                        f"{where}: {v.reason}",
                        reference[speed],
                        episodes[0].ball_dx,
                    )
                    self.candidates.put_speed(cid, decided[speed])
        verdict, reason = summary(list(decided.values()))
        log.info("%s: %s (%s)", cid, verdict, reason)
        return verdict, reason

    def primary_kick(self, c: Candidate) -> dict[float, float]:
        """The primary engine's ball travel per speed, where evolution played the motion:
        its stored nominal episode at the run's own speed (when the settle matches)."""
        if self.config.settle_s != self.config.gate.settle_s:
            return {}
        key = nominal_key(self.config, c.motion_hash)
        played = self._store.cached({key}).get(key)
        return {} if played is None else {self.config.speed: played.ball_dx}

    def _reference(self, c: Candidate, speed: float, nominal: Episode) -> float:
        """The fitness trials at ``speed`` must hold: the primary's own where evolution
        played at that speed, else the first stage's unperturbed play."""
        if (speed, self.config.gate.settle_s) == (self.config.speed, self.config.settle_s):
            return c.fitness
        return nominal.fitness

    def _trials(
        self, engine: str, motion: Motion, scenarios: list[Scenario], speeds: list[float]
    ) -> list[list[Episode]]:
        """Each scenario at each speed, one item per worker request; per speed, in order."""
        pool = self._pools.get(engine)
        if pool is None:
            raise GateError(f"no {engine} workers for validation")
        settings = default_settings(engine).with_(episode_s=self._episode_s)
        settle = self.config.gate.settle_s
        items = [
            EvalItem(len(scenarios) * i + k, motion=motion, scenario=sc, speed=s, settle_s=settle)
            for i, s in enumerate(speeds)
            for k, sc in enumerate(scenarios)
        ]
        results = pool.evaluate(items, settings, Scenario(), batch_size=1, stop=self._stop)
        return [
            [results[len(scenarios) * i + k][0] for k in range(len(scenarios))]
            for i in range(len(speeds))
        ]
