"""Perturbations of one episode: what the gate's trials, the study's realities and the
mock robot vary, each relative to the engine's settings (1 or 0: as they are).

A scenario file is JSON with any of these keys (the rest keep their defaults)::

    {"friction": 1.0, "ball_friction": 1.0, "ball_rolling": 1.0,
     "mass_scale": 1.0, "mass_jitter": 0.0, "com_jitter": 0.0,
     "ball_offset": [0.0, 0.0], "latency": 0.0,
     "stiffness_scale": 1.0, "damping_scale": 1.0, "torque_scale": 1.0, "backlash": 0.0,
     "floor_stiffness": 0.0, "floor_damping": 0.0, "floor_tilt": 0.0, "floor_tilt_dir": 0.0,
     "friction_cone": "", "seed": 0}
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import InputError
from models.files import is_number, read_json
from models.ids import content_id
from models.robot.body import Contacts
from models.task.settings import CONE_MODELS, Servo

G = 9.81
#: A sprung floor must be stiff enough not to sink the standing robot past this (m).
SINK_LIMIT_M = 0.01
#: The lowest floor stiffness that meets it: the NAO's weight over that sink (N/m).
MIN_FLOOR_STIFFNESS = 5.3 * G / SINK_LIMIT_M
#: Offsets the centre-of-mass draws from the mass draws (the same seed, other numbers).
COM_SEED = 7919
#: A scenario's friction model: the settings' own (""), or one of the two every engine has.
SCENARIO_CONES = ("", *CONE_MODELS)


@dataclass(frozen=True)
class Scenario:
    #: Factor on every sliding friction coefficient (robot-floor, ball-floor, ball-robot).
    friction: float = 1.0
    #: Further factors on the ball's sliding friction and on its rolling resistance.
    ball_friction: float = 1.0
    ball_rolling: float = 1.0
    #: Factor on every link mass (and inertia).
    mass_scale: float = 1.0
    #: Relative standard deviation of an extra per-link mass factor, drawn from ``seed``.
    mass_jitter: float = 0.0
    #: Standard deviation (m) of each link's centre-of-mass offset, drawn from ``seed``.
    com_jitter: float = 0.0
    #: Ball start (m, forward and left) relative to its default spot.
    ball_offset: tuple[float, float] = (0.0, 0.0)
    #: Servo command delay (s).
    latency: float = 0.0
    #: Factors on the servo's stiffness (kp), back-EMF damping and torque, and more gear
    #: play (rad), on top of the settings' servo.
    stiffness_scale: float = 1.0
    damping_scale: float = 1.0
    torque_scale: float = 1.0
    backlash: float = 0.0
    #: A sprung floor (N/m over the robot's whole weight, and N s/m); 0 keeps the
    #: engine's own stiff contact.
    floor_stiffness: float = 0.0
    floor_damping: float = 0.0
    #: The floor tilted by this many degrees, downhill towards ``floor_tilt_dir`` (deg
    #: from the robot's forward x towards its left y).
    floor_tilt: float = 0.0
    floor_tilt_dir: float = 0.0
    #: The friction model of this episode's contacts, "pyramidal" or "elliptic" (Coulomb's
    #: cone); "" keeps the settings' own. Both approximate a real floor's friction, which
    #: differs with the direction of slip (a carpet's grain), so no verdict should rest on
    #: one of them.
    friction_cone: str = ""
    seed: int = 0

    def __post_init__(self) -> None:
        checks = {
            "friction": (0.05, 5.0),
            "ball_friction": (0.05, 5.0),
            "ball_rolling": (0.0, 20.0),
            "mass_scale": (0.2, 5.0),
            "mass_jitter": (0.0, 0.5),
            "com_jitter": (0.0, 0.05),
            "latency": (0.0, 0.5),
            "stiffness_scale": (0.05, 5.0),
            "damping_scale": (0.0, 10.0),
            "torque_scale": (0.05, 2.0),
            "backlash": (0.0, 0.2),
            "floor_stiffness": (0.0, 1e9),
            "floor_damping": (0.0, 1e7),
            "floor_tilt": (0.0, 10.0),
            "floor_tilt_dir": (-360.0, 360.0),
        }
        for name, (lo, hi) in checks.items():
            value = getattr(self, name)
            if not is_number(value):
                raise InputError(f"scenario {name}: {value!r} is not a number")
            if not lo <= value <= hi:
                raise InputError(f"scenario {name}: {value} is outside [{lo}, {hi}]")
        if 0 < self.floor_stiffness < MIN_FLOOR_STIFFNESS:
            raise InputError(
                f"scenario floor_stiffness: {self.floor_stiffness:g} N/m would sink the robot "
                f"more than {1000 * SINK_LIMIT_M:g} mm (at least {MIN_FLOOR_STIFFNESS:g}, or 0)"
            )
        off = self.ball_offset
        if (
            not isinstance(off, tuple | list)
            or len(off) != 2
            or not all(is_number(v) and abs(v) <= 1.0 for v in off)
        ):
            raise InputError(f"scenario ball_offset: {off!r} must be two numbers within 1 m")
        if self.friction_cone not in SCENARIO_CONES:
            raise InputError(
                f"scenario friction_cone: {self.friction_cone!r} is not one of {SCENARIO_CONES}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"scenario seed: {self.seed!r} must be a non-negative integer")
        object.__setattr__(self, "ball_offset", (float(off[0]), float(off[1])))

    def contacts(self, base: Contacts) -> Contacts:
        """The friction in effect in this scenario, from the world's."""
        return Contacts(
            robot_ground=base.robot_ground * self.friction,
            ball_ground=base.ball_ground * self.friction * self.ball_friction,
            ball_rolling=base.ball_rolling * self.ball_rolling,
        )

    def servo(self, base: Servo) -> Servo:
        """The servo in effect in this scenario, from the settings'."""
        return replace(
            base,
            stiffness_scale=base.stiffness_scale * self.stiffness_scale,
            damping_scale=base.damping_scale * self.damping_scale,
            torque_scale=base.torque_scale * self.torque_scale,
            backlash=base.backlash + self.backlash,
        )

    def model_key(self) -> tuple[Any, ...]:
        """Everything of this scenario an engine writes into its model (masses, friction,
        the floor, gravity): a reset with the same key rewrites nothing."""
        drawn = self.seed if (self.mass_jitter or self.com_jitter) else -1
        return (
            self.mass_scale, self.mass_jitter, self.com_jitter, drawn, self.friction,
            self.ball_friction, self.ball_rolling, self.floor_stiffness, self.floor_damping,
            self.floor_tilt, self.floor_tilt_dir, self.friction_cone,
        )  # fmt: skip

    def cone(self, settings: str, engine_default: str) -> str:
        """The friction cone in effect, "pyramidal" or "elliptic": this scenario's, else the
        settings' (whose "default" is the engine's own)."""
        if self.friction_cone:
            return self.friction_cone
        return engine_default if settings == "default" else settings

    def gravity(self) -> tuple[float, float, float]:
        """Gravity in the world (m/s^2): tilting it is tilting the floor."""
        tilt, heading = math.radians(self.floor_tilt), math.radians(self.floor_tilt_dir)
        return (
            G * math.sin(tilt) * math.cos(heading),
            G * math.sin(tilt) * math.sin(heading),
            -G * math.cos(tilt),
        )

    def com_offsets(self, names: list[str]) -> dict[str, np.ndarray]:
        """Per-link centre-of-mass offsets (m), seeded; zeros without ``com_jitter``."""
        if not self.com_jitter:
            return {n: np.zeros(3) for n in names}
        rng = np.random.default_rng(self.seed + COM_SEED)
        return {n: rng.normal(0.0, self.com_jitter, 3) for n in names}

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
        """Without ``friction_cone`` when it keeps the settings' own: the ids of every
        episode stored before it existed stay valid."""
        d = asdict(self)
        d["ball_offset"] = list(self.ball_offset)
        if not self.friction_cone:
            del d["friction_cone"]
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
