"""The run's telemetry: what the evolver says about a run on ``dualsim/run/<run>/*``.

``progress`` (published once per generation) is :class:`Progress`; ``status`` (the
reply of the run's status queryable, for late joiners) is :class:`Status`. Both are
MessagePack maps with ``"v": 1`` and a ``"kind"`` (:mod:`models.wire.codec`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from models.wire.codec import Fields, pack, unpack


@dataclass(frozen=True)
class GenerationStats:
    """One finished generation as the run store keeps it: what :class:`Progress` and the
    reports are built from."""

    generation: int
    best: float
    mean: float
    worst: float
    best_genome: str
    #: Episodes simulated for this generation, and those found in the cache instead.
    evaluations: int
    cached: int
    wall_s: float
    workers: int
    #: Unix time the generation was stored.
    finished: float = 0.0

    @property
    def evals_per_s(self) -> float:
        return self.evaluations / self.wall_s if self.wall_s > 0 else 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Progress:
    """One generation done: published on the run's progress key, kept in the status."""

    run: str
    generation: int
    generations: int
    best: float
    mean: float
    worst: float
    best_genome: str
    evaluations: int
    cached: int
    evals_per_s: float
    workers: int
    eta_s: float
    time: float
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, run: str, generations: int, stats: GenerationStats, eta_s: float = 0.0) -> Progress:
        """The progress message of one stored generation of a run of ``generations``."""
        return cls(
            run=run,
            generation=stats.generation,
            generations=generations,
            best=stats.best,
            mean=stats.mean,
            worst=stats.worst,
            best_genome=stats.best_genome,
            evaluations=stats.evaluations,
            cached=stats.cached,
            evals_per_s=stats.evals_per_s,
            workers=stats.workers,
            eta_s=eta_s,
            time=stats.finished,
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def encode(self) -> bytes:
        return pack("progress", self.to_dict())

    @classmethod
    def from_fields(cls, f: Fields) -> Progress:
        return cls(
            run=f.str("run", 200),
            generation=f.int("generation", 0),
            generations=f.int("generations", 0),
            best=f.float("best"),
            mean=f.float("mean"),
            worst=f.float("worst"),
            best_genome=f.str("best_genome", 200),
            evaluations=f.int("evaluations", 0),
            cached=f.int("cached", 0),
            evals_per_s=f.float("evals_per_s", 0),
            workers=f.int("workers", 0),
            eta_s=f.float("eta_s", 0),
            time=f.float("time"),
            extra=f.map("extra").data if f.optional("extra") else {},
        )

    @classmethod
    def decode(cls, payload: bytes | None) -> Progress:
        return cls.from_fields(unpack(payload, "progress"))


@dataclass(frozen=True)
class Status:
    """The run's state for late joiners (the reply of the run's status queryable)."""

    run: str
    state: str
    config: dict[str, Any]
    settings: dict[str, Any]
    history: tuple[Progress, ...]
    workers: tuple[dict[str, Any], ...]

    def encode(self) -> bytes:
        return pack(
            "status",
            {
                "run": self.run,
                "state": self.state,
                "config": self.config,
                "settings": self.settings,
                "history": [p.to_dict() for p in self.history],
                "workers": list(self.workers),
            },
        )

    @classmethod
    def decode(cls, payload: bytes | None) -> Status:
        f = unpack(payload, "status")
        return cls(
            run=f.str("run", 200),
            state=f.str("state", 50),
            config=f.map("config").data,
            settings=f.map("settings").data,
            history=tuple(Progress.from_fields(p) for p in f.maps("history")),
            workers=tuple(w.data for w in f.maps("workers")),
        )
