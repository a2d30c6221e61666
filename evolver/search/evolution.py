"""The generation loop: ask the pool, tell the search, checkpoint, tell the world.

Generation g's checkpoint holds its population and the Generator state that
will breed generation g + 1 (the GA's; MAP-Elites replays the stored generations
instead), so resuming from any checkpoint replays exactly what an uninterrupted
run does. Fitness never depends on the Generator, and
every finished batch is stored at once, so a generation interrupted half-way
costs only its unfinished batches on resume.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import numpy as np

from evolver.pool.scheduler import Batch, PoolStopped, WorkerPool
from evolver.search.ga import initial_population, next_generation
from evolver.store import EvalKey, RunStore
from models.errors import InputError
from models.motion import genome
from models.repertoire.descriptors import AXES, descriptor
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.vocab import RunState
from models.wire.evaluation import EvalItem
from models.wire.telemetry import GenerationStats, Progress

log = logging.getLogger("evolver")

#: The primary engine's trial: the nominal world, no perturbation.
NOMINAL = Scenario()


def playback_settings_id(config: RunConfig) -> str:
    """The settings id evolution stores its episodes under: the primary engine's
    settings, and the playback where it is not the paper's (whose ids stay as they were)."""
    sid = config.sim_settings().settings_id()
    if (config.speed, config.settle_s) != (1.0, 0.0):
        sid += f"@{config.speed:g}+{config.settle_s:g}"
    return sid


def nominal_key(config: RunConfig, motion_hash: str) -> EvalKey:
    """Where evolution's play of a motion in the nominal world is stored."""
    return EvalKey(motion_hash, config.engine, playback_settings_id(config), NOMINAL.scenario_id())


class Evolution:
    def __init__(
        self,
        config: RunConfig,
        store: RunStore,
        pool: WorkerPool,
        run_id: str,
        hooks: list[Callable[[Progress], None]],
        stop: threading.Event,
    ) -> None:
        self.config, self.store, self.pool, self.run_id = config, store, pool, run_id
        self.hooks, self.stop = hooks, stop
        self.settings = config.sim_settings()
        self._sid = playback_settings_id(config)
        self._scenarios = config.evolution_scenarios()
        self._scenario_ids = [sc.scenario_id() for sc in self._scenarios]
        self._walls: list[float] = []

    def run(self) -> RunState:
        """Run to the last generation; returns how it ended (finished, or stopped early)."""
        rng = np.random.Generator(np.random.PCG64(self.config.seed))
        checkpoint = self.store.latest_checkpoint()
        if checkpoint is None:
            population = initial_population(self.config.population, rng)
            for i, seed in enumerate(self.config.seeds):
                population[i] = genome.from_hex(seed)
            self.store.save_checkpoint(0, population, rng.bit_generator.state)
            start = 0
        else:
            start, population = checkpoint.generation, checkpoint.population
            rng.bit_generator.state = checkpoint.rng_state
            stored = {s.generation: s for s in self.store.generations()}.get(start)
            if stored is not None:  # stopped after the last generation, before "finished"
                log.info("all %d generations are stored", start + 1)
                self._tell(stored)
                return RunState.FINISHED
            log.info("resuming at generation %d", start)
        breed = self._breeder(population, rng)
        for g in range(start, self.config.generations):
            t0 = time.monotonic()
            outcome = self._evaluate(population)
            if outcome is None:
                return RunState.STOPPED
            fitness, simulated, cached = outcome
            last = g + 1 == self.config.generations
            nxt = None if last else breed(population, fitness)
            wall = time.monotonic() - t0
            best = int(np.argmax(fitness))
            stats = GenerationStats(
                generation=g,
                best=float(fitness[best]),
                mean=float(fitness.mean()),
                worst=float(fitness.min()),
                best_genome=genome.to_hex(population[best]),
                evaluations=simulated,
                cached=cached,
                wall_s=wall,
                workers=self.pool.alive(),
            )
            stats = self.store.finish_generation(stats, fitness, nxt, rng.bit_generator.state)
            self._walls.append(wall)
            self._tell(stats)
            if nxt is not None:
                population = nxt
        return RunState.FINISHED

    def _breeder(
        self, population: np.ndarray, rng: np.random.Generator
    ) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """What makes the next generation from this one and its fitness: the GA, or the
        MAP-Elites archive and emitter replayed to where the run stands."""
        if self.config.search == "ga":
            return lambda pop, fitness: next_generation(pop, fitness, self.config.ga, rng)
        from evolver.search.map_elites import MapElites  # pyribs: seconds to import

        scored = self.store.scored_checkpoints()
        if scored:
            log.info("replaying %d generations of MAP-Elites from the store", len(scored))
        search = MapElites.resumed(self.config, scored, self.descriptors, population)
        return lambda pop, fitness: search.breed(pop, fitness, self.descriptors(pop))

    def descriptors(self, population: np.ndarray) -> np.ndarray:
        """Each genome's descriptor, from its stored play in the nominal world (NaN where
        the play has no path: the robot fell before its first sample)."""
        hashes = [genome.decode(bits, self.config.genome).content_hash() for bits in population]
        keys = [nominal_key(self.config, h) for h in hashes]
        plays = self.store.cached(set(keys))
        missing = [k.motion_hash for k in keys if k not in plays]
        if missing:
            raise InputError(f"motion {missing[0]} has no stored play in the nominal world")
        places = [descriptor(plays[k]) for k in keys]
        return np.array(
            [p if p is not None else (np.nan,) * len(AXES) for p in places], dtype=float
        )

    def _tell(self, stats: GenerationStats) -> None:
        progress = self._progress(stats)
        for hook in self.hooks:
            hook(progress)

    def _progress(self, stats: GenerationStats) -> Progress:
        recent = self._walls[-5:]
        left = self.config.generations - stats.generation - 1
        eta = left * sum(recent) / len(recent) if recent else 0.0
        return Progress.of(self.run_id, self.config.generations, stats, eta)

    def _evaluate(self, population: np.ndarray) -> tuple[np.ndarray, int, int] | None:
        """Each genome in each of the run's worlds (cached ones skipped); its fitness is
        the mean over the worlds, or the worst (``world_fitness``; the paper: one world,
        the nominal one)."""
        hexes = [genome.to_hex(bits) for bits in population]
        motions = [genome.decode(bits, self.config.genome) for bits in population]
        worlds = len(self._scenarios)
        keys = [
            EvalKey(m.content_hash(), self.config.engine, self._sid, sid)
            for m in motions
            for sid in self._scenario_ids
        ]
        known: dict[EvalKey, Episode] = self.store.cached(set(keys))
        todo: dict[EvalKey, int] = {}
        for i, k in enumerate(keys):
            if k not in known and k not in todo:
                todo[k] = i

        def store_batch(batch: Batch) -> None:
            self.store.put_evaluations(
                (keys[item_id], hexes[item_id // worlds], episode, batch.worker)
                for item_id, episode in batch.episodes
            )

        # Workers decode genomes with the default coding; any other coding sends motions.
        by_genome = self.config.genome == genome.DEFAULT_CODING
        play = {"speed": self.config.speed, "settle_s": self.config.settle_s}
        items = [
            EvalItem(
                i,
                genome=hexes[i // worlds] if by_genome else None,
                motion=None if by_genome else motions[i // worlds],
                scenario=None if i % worlds == 0 else self._scenarios[i % worlds],
                **play,
            )
            for i in todo.values()
        ]
        try:
            results = self.pool.evaluate(
                items, self.settings, NOMINAL, self.config.pool.batch_size, store_batch, self.stop
            )
        except PoolStopped:
            return None
        for i, (episode, _) in results.items():
            known[keys[i]] = episode
        scores = np.array([known[k].fitness for k in keys]).reshape(len(population), worlds)
        combined = scores.min(axis=1) if self.config.world_fitness == "min" else scores.mean(axis=1)
        return combined, len(items), len(keys) - len(items)
