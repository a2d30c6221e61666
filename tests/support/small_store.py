"""A small real run store for the tools' and the lab's tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evolver.gate.tables import GateStore, StudyRow
from evolver.store import RunStore
from models.gate.speeds import SpeedVerdict
from models.motion import genome
from models.motion.keyframes import sample_kick
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.vocab import Verdict
from models.wire.telemetry import GenerationStats


def small_store(db: Path) -> Path:
    """A small real store: three generations and two candidates, one with trials, a study
    episode and an execution."""
    config = RunConfig(population=4, generations=3)
    kick = genome.to_hex(genome.encode(sample_kick()))
    with RunStore(db) as store:
        settings = config.sim_settings()
        store.create_run(
            "r1",
            config.to_file_dict(),
            config.config_id(),
            settings.to_dict(),
            settings.settings_id(),
        )
        pop = np.zeros((4, genome.N_BITS), dtype=np.uint8)
        store.save_checkpoint(0, pop, {"state": 1})
        for g in range(3):
            stats = GenerationStats(
                generation=g,
                best=600.0 + 100 * g,
                mean=400.0 + 50 * g,
                worst=100.0,
                best_genome=kick,
                evaluations=4,
                cached=0,
                wall_s=1.0,
                workers=2,
            )
            store.finish_generation(stats, np.full(4, 500.0), pop, {"state": g + 2})
        gates = GateStore(store)
        motion = genome.decode(genome.from_hex(kick))
        gates.add("c0002-abc", kick, motion.content_hash(), 2, 800.0)
        gates.add("c0001-def", "0" * 104, "x" * 64, 1, 700.0)
        ep = Episode("mujoco", 750.0, 5.0, False, "", 0.3, 0.0, 12.0, 2500, 0.1)
        gates.transition("c0002-abc", "validating", "test", "test")
        gates.put_trials("c0002-abc", 0, 0.25, "mujoco", [({"friction": 1.0}, ep)] * 3)
        gates.put_speed("c0002-abc", SpeedVerdict(0.25, Verdict.VALIDATED, "no falls", 750.0, 0.5))
        gates.transition("c0002-abc", "validated", "no falls", "test", verdict="validated")
        gates.put_study([StudyRow("c0002-abc", "reality-bullet", 0.25, 0, ep)])
        gates.transition("c0002-abc", "approved", "test", "operator")
        gates.transition("c0002-abc", "executing", "test", "bridge")
        gates.put_execution(
            "x1",
            "c0002-abc",
            "mocky",
            "mock",
            0.25,
            "transferred",
            {"rms_error": 0.0312, "max_error": 0.12, "max_tilt_deg": 9.0},
        )
        gates.transition("c0002-abc", "transferred", "test", "bridge")
    return db
