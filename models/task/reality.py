"""Reality profiles: the robots and floors the mock robot runs and the study plays every
candidate on, each a TOML file (``format = "dualsim.reality/1"``).

A reality that is the validator plus mild noise only repeats the validator's verdict, so
a reality differs in structure: its own physics settings (a finer step, more solver
iterations, the other friction cone), its own servo (relative to the evaluators'), floor,
friction, masses and sensor noise. The project ships a fleet (``models/data/realities/``);
any file of the same form is taken, by path or by name. The gate never reads one: its
envelope comes from what varies between real NAOs and floors (:mod:`models.gate.rules`).

::

    format = "dualsim.reality/1"
    name = "worn-robot-on-slippery-carpet"
    description = "..."         # optional
    engine = "mujoco"            # or "bullet": the engine family it runs on
    seed = 0                     # draws mass errors (and, on the mock robot, sensor noise)
    [servo]                      # relative to the evaluators' servo
    stiffness_scale = 0.6
    damping_scale = 1.5
    torque_scale = 0.8
    armature_scale = 1.0
    backlash = 0.015             # rad of gear play
    latency = 0.03               # s
    [contacts]
    robot_ground = 0.7           # friction in effect, robot on the floor
    ball_ground = 0.35
    ball_rolling = 0.004         # m
    stiffness = 2.0e5            # N/m: a sprung floor (0 or absent: the engine's stiff one)
    damping = 1.5e3              # N s/m
    [floor]
    tilt = 0.0                   # deg
    tilt_dir = 0.0               # deg from forward towards the left
    [mass]
    scale = 1.03
    jitter = 0.05                # per-link relative spread, drawn from seed
    com_jitter = 0.0             # m, per-link centre-of-mass spread (MuJoCo family only)
    [sensors]
    joint_noise = 0.002          # rad
    imu_noise = 0.005            # rad
    [physics]                    # the family's reality defaults unless given
    timestep = 0.001
    solver_iterations = 40
    friction_cone = "pyramidal"
    integrator = "implicitfast"
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from models.errors import InputError
from models.files import load_toml
from models.tables import typed
from models.task.scenario import Scenario
from models.task.settings import SimSettings, default_settings
from models.vocab import ENGINES, Engine

FORMAT = "dualsim.reality/1"
#: A reality's physics unless its file says otherwise: finer than the evaluators'.
PHYSICS = {
    Engine.MUJOCO: {
        "timestep": 0.001,
        "solver_iterations": 40,
        "friction_cone": "pyramidal",
        "integrator": "implicitfast",
    },
    Engine.BULLET: {"timestep": 0.0025, "solver_iterations": 40, "friction_cone": "pyramidal"},
}
SECTIONS: dict[str, dict[str, str]] = {
    "servo": {
        "stiffness_scale": "float",
        "damping_scale": "float",
        "torque_scale": "float",
        "armature_scale": "float",
        "backlash": "float",
        "latency": "float",
    },
    "contacts": {
        "robot_ground": "float",
        "ball_ground": "float",
        "ball_rolling": "float",
        "stiffness": "float",
        "damping": "float",
    },
    "floor": {"tilt": "float", "tilt_dir": "float"},
    "mass": {"scale": "float", "jitter": "float", "com_jitter": "float"},
    "sensors": {"joint_noise": "float", "imu_noise": "float"},
    "physics": {
        "timestep": "float",
        "solver_iterations": "int",
        "friction_cone": "str",
        "integrator": "str",
    },
}
TOP = {"format": "str", "name": "str", "description": "str", "engine": "str", "seed": "int"}
#: The reality the mock robot runs unless told otherwise.
DEFAULT = "lab-nao-on-competition-carpet"


@dataclass(frozen=True)
class Reality:
    name: str
    engine: str
    settings: SimSettings
    scenario: Scenario
    #: Standard deviation of the joint encoders (rad) and of the IMU angles (rad).
    joint_noise: float
    imu_noise: float
    description: str = ""

    def with_seed(self, seed: int) -> Reality:
        """The same reality with other draws of its masses (the study's repeats)."""
        return replace(self, scenario=replace(self.scenario, seed=seed))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Reality:
        for key in data:
            if key not in TOP and key not in SECTIONS:
                known = ", ".join([*sorted(TOP), *(f"[{k}]" for k in SECTIONS)])
                raise InputError(f"{key}: unknown key (known: {known})")
        top = typed({k: v for k, v in data.items() if k not in SECTIONS}, "", TOP)
        if top.get("format") != FORMAT:
            raise InputError(f"format: must be {FORMAT!r}, got {top.get('format')!r}")
        for key in ("name", "engine"):
            if key not in top:
                raise InputError(f"{key}: missing")
        engine = top["engine"]
        if engine not in ENGINES:
            raise InputError(f"engine: {engine!r} is not one of {', '.join(ENGINES)}")
        s = {name: typed(data.get(name, {}), name, keys) for name, keys in SECTIONS.items()}
        try:
            return cls._build(top, s)
        except InputError as exc:
            raise _by_file_key(exc) from None

    @classmethod
    def _build(cls, top: dict[str, Any], s: dict[str, dict[str, Any]]) -> Reality:
        engine = top["engine"]
        base = default_settings(engine)
        servo, contacts, floor, mass, sensors = (
            s["servo"], s["contacts"], s["floor"], s["mass"], s["sensors"]
        )  # fmt: skip
        friction = ("robot_ground", "ball_ground", "ball_rolling")
        settings = base.with_(
            **(PHYSICS[engine] | s["physics"]),
            servo=replace(base.servo, **{k: v for k, v in servo.items() if k != "latency"}),
            contacts=replace(base.contacts, **{k: contacts[k] for k in friction if k in contacts}),
        )
        scenario = Scenario(
            mass_scale=mass.get("scale", 1.0),
            mass_jitter=mass.get("jitter", 0.0),
            com_jitter=mass.get("com_jitter", 0.0),
            latency=servo.get("latency", 0.0),
            floor_stiffness=contacts.get("stiffness", 0.0),
            floor_damping=contacts.get("damping", 0.0),
            floor_tilt=floor.get("tilt", 0.0),
            floor_tilt_dir=floor.get("tilt_dir", 0.0),
            seed=top.get("seed", 0),
        )
        if engine == Engine.BULLET and scenario.com_jitter:
            raise InputError("mass.com_jitter: a PyBullet reality cannot move centres of mass")
        noise = {k: sensors.get(k, 0.0) for k in ("joint_noise", "imu_noise")}
        for k, v in noise.items():
            if not 0.0 <= v <= 0.5:
                raise InputError(f"sensors.{k}: {v} is outside [0, 0.5] rad")
        return cls(
            top["name"], engine, settings, scenario, description=top.get("description", ""), **noise
        )

    @classmethod
    def load(cls, path: str | Path) -> Reality:
        return load_toml(path, cls.from_dict)


#: The settings' and the scenario's field names as the reality file's keys, so that an
#: out-of-range value is refused by the key the user wrote.
FILE_KEYS = {
    **{k: f"servo.{k}" for k in SECTIONS["servo"]},
    **{k: f"physics.{k}" for k in SECTIONS["physics"]},
    **{k: f"contacts.{k}" for k in ("robot_ground", "ball_ground", "ball_rolling")},
    "floor_stiffness": "contacts.stiffness",
    "floor_damping": "contacts.damping",
    "floor_tilt": "floor.tilt",
    "floor_tilt_dir": "floor.tilt_dir",
    "mass_scale": "mass.scale",
    "mass_jitter": "mass.jitter",
    "com_jitter": "mass.com_jitter",
}


def _by_file_key(exc: InputError) -> InputError:
    """``settings stiffness_scale: ...`` as ``servo.stiffness_scale: ...``."""
    head, sep, rest = str(exc).partition(": ")
    field = head.split(" ")[-1]
    return InputError(f"{FILE_KEYS[field]}{sep}{rest}") if field in FILE_KEYS and sep else exc


def shipped() -> dict[str, str]:
    """The fleet the project ships: name -> the file's text."""
    folder = resources.files("models").joinpath("data/realities")
    out = {}
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            out[entry.name.removesuffix(".toml")] = entry.read_text("utf-8")
    return out


def fleet() -> list[Reality]:
    """Every shipped reality."""
    out = []
    for name, text in shipped().items():
        try:
            out.append(Reality.from_dict(tomllib.loads(text)))
        except (tomllib.TOMLDecodeError, InputError) as exc:
            raise InputError(f"shipped reality {name}: {exc}") from None
    return out


def _checked(data: dict[str, Any]) -> dict[str, Any]:
    Reality.from_dict(data)
    return data


def reality_table(name_or_path: str | Path = DEFAULT) -> tuple[str, dict[str, Any]]:
    """(where it came from, the file's table) of a shipped reality's name or a file,
    checked to be a reality: what an ablation takes apart."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return str(path), load_toml(path, _checked)
    known = shipped()
    if str(name_or_path) not in known:
        raise InputError(
            f"no reality {str(name_or_path)!r}: give a file, or one of {', '.join(known)}"
        )
    return f"shipped reality {name_or_path}", tomllib.loads(known[str(name_or_path)])


def reality(name_or_path: str | Path = DEFAULT) -> Reality:
    """A reality by the name of a shipped one, or from a file."""
    where, data = reality_table(name_or_path)
    try:
        return Reality.from_dict(data)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
