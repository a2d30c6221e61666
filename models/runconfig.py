"""The run file (TOML): every number of a run, the paper's values by default.

::

    [run]
    seed = 0
    population = 120        # the paper
    generations = 500       # the paper
    engine = "bullet"       # primary engine

    [ga]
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
    batch_size = 0          # 0: about 16 batches per worker
    batch_timeout_s = 60.0  # a batch not answered by then goes to another worker
    pipeline = 2            # batches in flight per worker

    [gate]                  # see models/gate.py for the verdict rule
    threshold = 1000.0      # primary fitness for a generation's best to become a candidate
    trials = 5              # K trials per validation stage
    unstable_fraction = 0.5
    instability_tilt_deg = 30.0
    hold_ratio = 0.6
    validator_workers = 1   # local workers per validation engine
    ticket_ttl_s = 600.0
    max_speed = 1.0         # fastest speed factor a ticket may carry

    [[gate.stages]]         # the chain after the primary engine, in order
    engine = "mujoco"
    [gate.stages.perturb]
    friction = [0.8, 1.2]
    mass_scale = [0.95, 1.05]
    mass_jitter = 0.03
    ball_offset = 0.01      # m, either way, both axes
    latency = [0.0, 0.03]   # s

Unknown keys, wrong types and out-of-range values are refused with the key's
dotted name.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from models.errors import InputError
from models.files import read_text
from models.gate.rules import GateConfig, Perturbation, Stage, Thresholds
from models.ids import content_id
from models.motion.genome import GenomeCoding
from models.task.settings import SimSettings, default_settings
from models.vocab import ENGINES
from models.wire.evaluation import MAX_REQUEST_STEPS, request_steps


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
    engine: str = "bullet"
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
        steps = request_steps(self.sim_settings(), 1)  # refuses a bad [sim] table now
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

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_file_dict(self) -> dict[str, Any]:
        """This config in the run file's sections: ``from_dict(c.to_file_dict()) == c``."""
        d = self.to_dict()
        gate = d["gate"]
        return {
            "run": {k: d[k] for k in ("seed", "population", "generations", "engine")},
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
        run_keys = ("seed", "population", "generations", "engine")
        run = _typed(
            data.get("run", {}), "run", {k: v for k, v in _types(cls).items() if k in run_keys}
        )
        return cls(
            **run,
            ga=GAConfig(**_typed(data.get("ga", {}), "ga", _types(GAConfig))),
            genome=GenomeCoding(**_typed(data.get("genome", {}), "genome", _types(GenomeCoding))),
            sim=dict(_table(data.get("sim", {}), "sim")),
            pool=PoolConfig(**_typed(data.get("pool", {}), "pool", _types(PoolConfig))),
            gate=gate_from_dict(_table(data.get("gate", {}), "gate")),
        )

    @classmethod
    def load(cls, path: str | Path) -> RunConfig:
        try:
            data = tomllib.loads(read_text(path))
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{path}: not TOML ({exc})") from None
        try:
            return cls.from_dict(data)
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None


_KIND_NAMES = {"int": "an integer", "float": "a number", "str": "a string"}


def gate_from_dict(table: dict[str, Any]) -> GateConfig:
    """The ``[gate]`` section, with its ``[[gate.stages]]`` and their ``perturb`` tables."""
    plain = {k: v for k, v in table.items() if k != "stages"}
    top = _typed(plain, "gate", _types(GateConfig) | _types(Thresholds))
    thresholds = Thresholds(**{k: top.pop(k) for k in list(top) if k in _types(Thresholds)})
    stages = []
    raw = table.get("stages", [asdict(Stage())])
    if not isinstance(raw, list | tuple) or not all(isinstance(s, dict) for s in raw):
        raise InputError("gate.stages: must be an array of tables ([[gate.stages]])")
    for s in raw:
        entry = _typed(
            {k: v for k, v in s.items() if k != "perturb"}, "gate.stages", {"engine": "str"}
        )
        perturb = _table(s.get("perturb", {}), "gate.stages.perturb")
        known = _types(Perturbation)
        for key in perturb:
            if key not in known:
                raise InputError(
                    f"gate.stages.perturb.{key}: unknown key (known: {', '.join(sorted(known))})"
                )
        stages.append(Stage(engine=entry.get("engine", "mujoco"), perturb=Perturbation(**perturb)))
    return GateConfig(**top, thresholds=thresholds, stages=tuple(stages))


def _types(cls: type) -> dict[str, str]:
    """Field name -> annotation text (``from __future__ import annotations`` keeps them strings)."""
    return {f.name: str(f.type) for f in fields(cls)}


def _table(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise InputError(f"{where}: must be a table")
    return value


def _typed(value: Any, where: str, types: dict[str, Any]) -> dict[str, Any]:
    table = _table(value, where)
    out = {}
    for key, v in table.items():
        if key not in types:
            raise InputError(f"{where}.{key}: unknown key (known: {', '.join(sorted(types))})")
        kind = types[key]
        ok = {
            "int": isinstance(v, int) and not isinstance(v, bool),
            "float": isinstance(v, int | float) and not isinstance(v, bool),
            "str": isinstance(v, str),
        }[kind]
        if not ok:
            raise InputError(f"{where}.{key}: must be {_KIND_NAMES[kind]}, got {v!r}")
        out[key] = float(v) if kind == "float" else v
    return out


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{name}: must be finite, got {value}")
    if not lo <= value <= hi:
        raise InputError(f"{name}: {value} is outside [{lo}, {hi}]")
