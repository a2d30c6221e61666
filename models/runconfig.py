"""The run file (TOML): every number of a run, the paper's values by default.

::

    [run]
    seed = 0
    population = 120        # the paper
    generations = 500       # the paper
    engine = "bullet"       # primary engine
    speed = 1.0             # playback evolution scores at (the paper: 1; models/motion/speed.py)
    settle_s = 0.0          # s held after the motion, in evolution (the paper: none)
    perturbed_trials = 0    # also play each genome in this many worlds of the envelope
                            # (the first gate stage's) (the paper: 0)
    world_fitness = "mean"  # a genome's fitness over its worlds: "mean" or "min" (its worst)
    seeds = []              # genomes (hex) evolved earlier, put first into generation 0; each
                            # that reaches the gate's threshold there becomes a candidate
    search = "ga"           # "ga": the paper's GA; "map-elites": bred from the elites of
                            # a pyribs archive (evolver/search/map_elites.py)

    [ga]                    # map-elites breeds with crossover_rate and mutation_rate too
    tournament_size = 3     # the paper gives none; 3 is mild pressure for 120
    crossover_rate = 0.2    # single-point, per pair (the paper)
    mutation_rate = 0.01    # per bit (the paper)
    elitism = 1             # the paper

    [genome]
    d_min = 0.1             # s, duration of value 0
    d_step = 0.1            # s per duration step

    [sim]                   # overrides of the primary engine's settings
    episode_s = 5.0         # T, the paper
    timestep = 0.005
    solver_iterations = 10

    [pool]
    batch_size = 0          # 0: about 32 batches per worker
    batch_timeout_s = 60.0  # a batch not answered by then goes to another worker
    pipeline = 2            # batches in flight per worker

    [gate]                  # see models/gate/rules.py for the verdict rule
    threshold = 1000.0      # primary fitness for a generation's best to become a candidate
    elites = 200            # when evolution ends, the repertoire's best elites at or above
                            # the threshold become candidates too (0: none)
    trials = 5              # K trials per validation stage and speed
    unstable_fraction = 0.5
    instability_tilt_deg = 30.0
    hold_ratio = 0.6
    kick_share = 0.5        # median trial ball travel, share of the unperturbed trial's
    validator_workers = 1   # local workers per validation engine (0: none; a stage on the
                            # primary's engine then shares the local primary workers)
    ticket_ttl_s = 600.0     # s, at most 600 (a bridge also asks the evolver at execute time)
    max_speed = 1.0         # fastest speed factor a ticket may carry
    speeds = [0.25, 0.5, 1.0]   # validated one by one; a ticket only for a validated one
    settle_s = 1.0          # s the robot must stay up after the motion
    ramp = [0.25, 0.5, 1.0]     # per robot: a step opens after a transfer at the one below

    [[gate.stages]]         # the chain after the primary engine, in order
    engine = "mujoco"
    [gate.stages.perturb]   # what varies between real NAOs and floors (estimates)
    friction = [0.6, 1.3]           # robot-floor and all sliding friction, factor
    ball_friction = [0.7, 1.3]      # the ball's sliding friction, factor on top
    ball_rolling = [0.5, 2.5]       # the ball's rolling resistance, factor
    mass_scale = [0.97, 1.08]
    mass_jitter = 0.05              # per-link relative spread
    com_jitter = 0.003              # m per link (0 for a bullet stage)
    ball_offset = 0.01              # m, either way, both axes
    latency = [0.0, 0.05]           # s
    stiffness_scale = [0.6, 1.1]    # servo kp, factor
    damping_scale = [0.8, 1.6]      # back-EMF damping, factor
    torque_scale = [0.7, 1.0]       # stall torque and cap, factor
    backlash = [0.0, 0.03]          # rad of gear play
    floor_stiffness = [5e4, 5e6]    # N/m, log-uniform: foam mat to hard floor
    floor_tilt = 1.0                # deg at most, any direction
    friction_cones = ["pyramidal", "elliptic"]  # taken in turn: K >= 2 trials meet both

Unknown keys, wrong types and out-of-range values are refused with the key's
dotted name.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from models.errors import InputError
from models.files import load_toml
from models.gate.rules import GateConfig, Perturbation, Stage, Thresholds
from models.ids import content_id
from models.motion.genome import GenomeCoding, from_hex
from models.tables import table, typed
from models.task.scenario import Scenario
from models.task.settings import SimSettings, default_settings
from models.vocab import ENGINES, Engine, StageKind
from models.wire.evaluation import MAX_REQUEST_STEPS, EvalItem, request_steps

#: The ``[run]`` section's keys.
RUN_KEYS = (
    "seed", "population", "generations", "engine", "speed", "settle_s", "perturbed_trials",
    "world_fitness", "seeds", "search",
)  # fmt: skip
#: How a genome's fitnesses over evolution's worlds become one: their mean, or the worst
#: (a kick then counts only as far as it holds in every world).
WORLD_FITNESS = ("mean", "min")
#: What breeds each generation from the last, by its word in a run file and as people
#: write it: the paper's GA, or MAP-Elites over the repertoire's grid (a generation is
#: then one batch the archive's emitter asks for).
SEARCH_NAMES = {"ga": "GA", "map-elites": "MAP-Elites"}
SEARCHES = tuple(SEARCH_NAMES)


@dataclass(frozen=True)
class GAConfig:
    tournament_size: int = 3
    crossover_rate: float = 0.2
    mutation_rate: float = 0.01
    elitism: int = 1


@dataclass(frozen=True)
class PoolConfig:
    batch_size: int = 0
    batch_timeout_s: float = 60.0
    pipeline: int = 2


@dataclass(frozen=True)
class RunConfig:
    seed: int = 0
    population: int = 120
    generations: int = 500
    engine: str = Engine.BULLET
    speed: float = 1.0
    settle_s: float = 0.0
    #: Worlds of the gate's envelope each genome also plays in.
    perturbed_trials: int = 0
    #: How its fitnesses over the worlds become one (:data:`WORLD_FITNESS`).
    world_fitness: str = "mean"
    #: Genomes evolved earlier (hex), the first members of generation 0.
    seeds: tuple[str, ...] = ()
    #: What breeds the next generation (:data:`SEARCHES`).
    search: str = "ga"
    ga: GAConfig = field(default_factory=GAConfig)
    genome: GenomeCoding = field(default_factory=GenomeCoding)
    sim: dict[str, Any] = field(default_factory=dict)
    pool: PoolConfig = field(default_factory=PoolConfig)
    gate: GateConfig = field(default_factory=GateConfig)

    def __post_init__(self) -> None:
        _check_range("run.population", self.population, 2, 100_000)
        _check_range("run.generations", self.generations, 1, 1_000_000)
        _check_range("run.seed", self.seed, 0, 2**63 - 1)
        if self.engine not in ENGINES:
            raise InputError(f"run.engine: {self.engine!r} is not one of {', '.join(ENGINES)}")
        _check_range("ga.tournament_size", self.ga.tournament_size, 1, self.population)
        _check_range("ga.crossover_rate", self.ga.crossover_rate, 0.0, 1.0)
        _check_range("ga.mutation_rate", self.ga.mutation_rate, 0.0, 1.0)
        _check_range("ga.elitism", self.ga.elitism, 0, self.population - 1)
        _check_range("genome.d_min", self.genome.d_min, 0.01, 10.0)
        _check_range("genome.d_step", self.genome.d_step, 0.0, 10.0)
        _check_range("pool.batch_size", self.pool.batch_size, 0, 1000)
        _check_range("pool.batch_timeout_s", self.pool.batch_timeout_s, 0.1, 86_400.0)
        _check_range("pool.pipeline", self.pool.pipeline, 1, 16)
        _check_range("run.speed", self.speed, 0.01, 1.0)
        _check_range("run.settle_s", self.settle_s, 0.0, 60.0)
        _check_range("run.perturbed_trials", self.perturbed_trials, 0, 100)
        if self.world_fitness not in WORLD_FITNESS:
            raise InputError(
                f"run.world_fitness: {self.world_fitness!r} is not one of "
                + ", ".join(WORLD_FITNESS)
            )
        if self.search not in SEARCHES:
            raise InputError(f"run.search: {self.search!r} is not one of {', '.join(SEARCHES)}")
        _check_seeds(self.seeds, self.population)
        item = EvalItem(0, genome="", speed=self.speed, settle_s=self.settle_s)
        steps = request_steps(self.sim_settings(), [item])  # refuses a bad [sim] table now
        if steps > MAX_REQUEST_STEPS:
            raise InputError(
                f"sim: one evaluation would take {steps:,} physics steps, more than a worker "
                f"accepts ({MAX_REQUEST_STEPS:,}): shorten episode_s or lengthen timestep"
            )

    def sim_settings(self) -> SimSettings:
        """The primary engine's settings with the run's ``[sim]`` overrides."""
        base = default_settings(self.engine).to_dict()
        for key, value in self.sim.items():
            if key not in base or key in ("engine", "servo", "contacts"):
                raise InputError(f"sim.{key}: unknown key")
            base[key] = value
        try:
            return SimSettings.from_dict(base)
        except InputError as exc:
            raise InputError(f"sim: {exc}") from None

    def evolution_scenarios(self) -> tuple[Scenario, ...]:
        """The worlds every genome plays in: the nominal one, then ``perturbed_trials``
        drawn once per run seed from the first gate stage's envelope (centres of mass
        held where the primary engine cannot move them)."""
        envelope = self.gate.stages[0].perturb
        if self.engine == Engine.BULLET:
            envelope = replace(envelope, com_jitter=0.0)
        drawn = (
            envelope.trial(f"evolution/{self.seed}", 0, k)
            for k in range(1, self.perturbed_trials + 1)
        )
        return (Scenario(), *drawn)

    def evolution_world_ids(self) -> list[str]:
        """The scenario ids of :meth:`evolution_scenarios`: what a store keeps of them."""
        return [s.scenario_id() for s in self.evolution_scenarios()]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_file_dict(self) -> dict[str, Any]:
        """This config in the run file's sections: ``from_dict(c.to_file_dict()) == c``."""
        d = self.to_dict()
        gate = d["gate"]
        return {
            "run": {k: d[k] for k in RUN_KEYS},
            "ga": d["ga"],
            "genome": d["genome"],
            "sim": d["sim"],
            "pool": d["pool"],
            "gate": {
                **{k: v for k, v in gate.items() if k not in ("thresholds", "stages")},
                **gate["thresholds"],
                "stages": gate["stages"],
            },
        }

    def config_id(self) -> str:
        return content_id(self.to_dict())

    def with_overrides(self, **changes: Any) -> RunConfig:
        """Command-line flags over the file; ``None`` means not given."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunConfig:
        sections = {"run", "ga", "genome", "sim", "pool", "gate"}
        for key in data:
            if key not in sections:
                raise InputError(f"{key}: unknown section (known: {', '.join(sorted(sections))})")
        run_table = dict(table(data.get("run", {}), "run"))
        seeds = run_table.pop("seeds", [])
        if not isinstance(seeds, list | tuple) or not all(isinstance(g, str) for g in seeds):
            raise InputError("run.seeds: must be a list of genomes (hex strings)")
        plain = {k: v for k, v in _types(cls).items() if k in RUN_KEYS and k != "seeds"}
        run = typed(run_table, "run", plain)
        return cls(
            seeds=tuple(seeds),
            **run,
            ga=GAConfig(**typed(data.get("ga", {}), "ga", _types(GAConfig))),
            genome=GenomeCoding(**typed(data.get("genome", {}), "genome", _types(GenomeCoding))),
            sim=dict(table(data.get("sim", {}), "sim")),
            pool=PoolConfig(**typed(data.get("pool", {}), "pool", _types(PoolConfig))),
            gate=gate_from_dict(table(data.get("gate", {}), "gate")),
        )

    @classmethod
    def load(cls, path: str | Path) -> RunConfig:
        return load_toml(path, cls.from_dict)


def differences(a: Any, b: Any, prefix: str = "") -> list[str]:
    """Each dotted key (or list index) whose value differs between two run files' tables
    (``a`` the stored one), as ``key = <b's> (the database has <a's>)``."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [
            line
            for key in sorted(set(a) | set(b))
            for line in differences(a.get(key), b.get(key), f"{prefix}.{key}" if prefix else key)
        ]
    if _tables(a) and _tables(b):
        return [
            line
            for i in range(max(len(a), len(b)))
            for line in differences(_at(a, i), _at(b, i), f"{prefix}[{i}]")
        ]
    return [] if a == b else [f"{prefix} = {_toml(b)} (the database has {_toml(a)})"]


def _tables(value: Any) -> bool:
    """A list of tables (``[[gate.stages]]``), compared item by item."""
    return isinstance(value, list | tuple) and all(isinstance(v, dict) for v in value)


def _at(items: Any, i: int) -> Any:
    return items[i] if i < len(items) else None


def _toml(value: Any, width: int = 72) -> str:
    """A value as a run file writes it (lists in brackets, strings in double quotes),
    cut short past ``width`` characters."""
    text = "absent" if value is None else json.dumps(value, default=str)
    return text if len(text) <= width else text[: width - 1] + "…"


def gate_from_dict(section: dict[str, Any]) -> GateConfig:
    """The ``[gate]`` section, with its ``[[gate.stages]]`` and their ``perturb`` tables."""
    lists = ("speeds", "ramp")
    plain = {k: v for k, v in section.items() if k not in ("stages", *lists)}
    types = {k: v for k, v in (_types(GateConfig) | _types(Thresholds)).items() if k not in lists}
    top = typed(plain, "gate", types)
    for name in lists:
        if name in section:
            values = section[name]
            if not isinstance(values, list) or not all(
                isinstance(s, int | float) and not isinstance(s, bool) for s in values
            ):
                raise InputError(f"gate.{name}: must be a list of numbers, got {values!r}")
            top[name] = tuple(float(s) for s in values)
    thresholds = Thresholds(**{k: top.pop(k) for k in list(top) if k in _types(Thresholds)})
    stages = []
    raw = section.get("stages", [asdict(Stage())])
    if not isinstance(raw, list | tuple) or not all(isinstance(s, dict) for s in raw):
        raise InputError("gate.stages: must be an array of tables ([[gate.stages]])")
    for s in raw:
        entry = typed(
            {k: v for k, v in s.items() if k != "perturb"},
            "gate.stages",
            {"engine": "str", "kind": "str", "threshold": "float"},
        )
        perturb = dict(table(s.get("perturb", {}), "gate.stages.perturb"))
        if entry.get("engine") == Engine.BULLET:  # PyBullet cannot move centres of mass
            perturb.setdefault("com_jitter", 0.0)
        known = _types(Perturbation)
        for key in perturb:
            if key not in known:
                raise InputError(
                    f"gate.stages.perturb.{key}: unknown key (known: {', '.join(sorted(known))})"
                )
        envelope = Perturbation(**perturb)
        if entry.get("kind") == StageKind.PREDICTOR and envelope != Perturbation():
            raise InputError("gate.stages.perturb: a predictor stage plays nothing to perturb")
        stages.append(Stage(**entry, perturb=envelope))
    return GateConfig(**top, thresholds=thresholds, stages=tuple(stages))


def _types(cls: type) -> dict[str, str]:
    """Field name -> annotation text (``from __future__ import annotations`` keeps them strings)."""
    return {f.name: str(f.type) for f in fields(cls)}


def _check_seeds(seeds: tuple[str, ...], population: int) -> None:
    if len(seeds) > population:
        raise InputError(f"run.seeds: {len(seeds)} genomes, more than the population {population}")
    for i, text in enumerate(seeds):
        try:
            from_hex(text)
        except (InputError, ValueError) as exc:
            raise InputError(f"run.seeds[{i}]: {exc}") from None


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{name}: must be finite, got {value}")
    if not lo <= value <= hi:
        raise InputError(f"{name}: {value} is outside [{lo}, {hi}]")
