"""Perturbations of one episode: what the gate's trials and the mock robot vary.

A scenario file is JSON with any of these keys (the rest keep their defaults)::

    {"friction": 1.0, "mass_scale": 1.0, "mass_jitter": 0.0,
     "ball_offset": [0.0, 0.0], "latency": 0.0, "seed": 0}
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import InputError
from models.files import is_number, read_json
from models.ids import content_id


@dataclass(frozen=True)
class Scenario:
    #: Factor on every sliding friction coefficient.
    friction: float = 1.0
    #: Factor on every link mass (and inertia).
    mass_scale: float = 1.0
    #: Relative standard deviation of an extra per-link mass factor, drawn from ``seed``.
    mass_jitter: float = 0.0
    #: Ball start (m, forward and left) relative to its default spot.
    ball_offset: tuple[float, float] = (0.0, 0.0)
    #: Servo command delay (s).
    latency: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        checks = {
            "friction": (0.05, 5.0),
            "mass_scale": (0.2, 5.0),
            "mass_jitter": (0.0, 0.5),
            "latency": (0.0, 0.5),
        }
        for name, (lo, hi) in checks.items():
            value = getattr(self, name)
            if not is_number(value):
                raise InputError(f"scenario {name}: {value!r} is not a number")
            if not lo <= value <= hi:
                raise InputError(f"scenario {name}: {value} is outside [{lo}, {hi}]")
        off = self.ball_offset
        if (
            not isinstance(off, tuple | list)
            or len(off) != 2
            or not all(is_number(v) and abs(v) <= 1.0 for v in off)
        ):
            raise InputError(f"scenario ball_offset: {off!r} must be two numbers within 1 m")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"scenario seed: {self.seed!r} must be a non-negative integer")
        object.__setattr__(self, "ball_offset", (float(off[0]), float(off[1])))

    def link_mass_factors(self, names: list[str]) -> dict[str, float]:
        """Per-link mass factor: ``mass_scale`` times a seeded jitter, reproducible."""
        if self.mass_jitter:
            jitter = np.random.default_rng(self.seed).normal(0.0, self.mass_jitter, len(names))
        else:
            jitter = np.zeros(len(names))
        return {n: self.mass_scale * max(0.1, 1.0 + j) for n, j in zip(names, jitter, strict=True)}

    def scenario_id(self) -> str:
        """Part of every cached evaluation's key."""
        return content_id(self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ball_offset"] = list(self.ball_offset)
        return d

    @classmethod
    def from_dict(cls, data: Any) -> Scenario:
        if not isinstance(data, dict):
            raise InputError("a scenario must be a JSON object")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(
                f"scenario: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})"
            )
        if isinstance(data.get("ball_offset"), list):
            data = {**data, "ball_offset": tuple(data["ball_offset"])}
        return cls(**data)

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        data = read_json(path)
        try:
            return cls.from_dict(data)
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None
