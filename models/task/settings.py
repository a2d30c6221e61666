"""Simulator settings. Fitness depends on them, so a run fixes them and records them
(``settings_id`` is part of every cached evaluation's key)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from models.checks import integer, number
from models.errors import InputError
from models.ids import content_id
from models.robot.body import Contacts
from models.vocab import ENGINES, Engine

#: The two friction models every engine has (a pyramid of facets, Coulomb's cone).
CONE_MODELS = ("pyramidal", "elliptic")
FRICTION_CONES = ("default", *CONE_MODELS)
INTEGRATORS = ("implicitfast", "euler", "implicit", "rk4")
SOLVERS = ("newton", "cg", "pgs")


@dataclass(frozen=True)
class Servo:
    """The NAO joint servo, the same law in every engine (:mod:`models.robot.actuators`):
    its estimated constants and the factors a scenario or a reality varies. The reference
    it tracks is rate-limited to the NAO's joint velocity (:mod:`sims.task.actuation`).
    """

    #: Position error (rad) at which the motor board gives full duty: kp = stall / this.
    saturation_error: float = 0.1
    #: Gear efficiency between the motor's and the joint's torque (estimated).
    gear_efficiency: float = 0.7
    #: Viscous gear friction (N m s/rad, estimated; the wrists get a tenth).
    friction: float = 0.05
    #: Factors on kp, on the back-EMF damping, on the torque (stall and cap), on the rotor
    #: inertia: 1 is the nominal NAO.
    stiffness_scale: float = 1.0
    damping_scale: float = 1.0
    torque_scale: float = 1.0
    armature_scale: float = 1.0
    #: Gear play (rad): the servo's reference moves only once the command leaves it.
    backlash: float = 0.0


@dataclass(frozen=True)
class SimSettings:
    engine: str
    #: Physics step (s); must divide ``control_dt``.
    timestep: float
    solver_iterations: int
    #: Episode length T (s), as in the paper.
    episode_s: float = 5.0
    #: Control period (s): the NAO's DCM runs at 100 Hz.
    control_dt: float = 0.01
    #: A fall: torso tilted past this (deg), or any non-foot part touching the ground.
    fall_tilt_deg: float = 45.0
    servo: Servo = field(default_factory=Servo)
    contacts: Contacts = field(default_factory=Contacts)
    #: "default" (PyBullet: implicit cone, MuJoCo: pyramid), "pyramidal" or "elliptic".
    friction_cone: str = "default"
    #: MuJoCo only: its integrator and constraint solver (PyBullet has one of each).
    integrator: str = "implicitfast"
    solver: str = "newton"

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {self.engine!r}")
        number("settings timestep", self.timestep, 1e-5, 0.1)
        number("settings control_dt", self.control_dt, 1e-3, 0.1)
        number("settings episode_s", self.episode_s, 0.01, 3600.0)
        number("settings fall_tilt_deg", self.fall_tilt_deg, 1.0, 180.0)
        integer("settings solver_iterations", self.solver_iterations, 1, 10_000)
        for name, options in (("integrator", INTEGRATORS), ("solver", SOLVERS)):
            if getattr(self, name) not in options:
                raise InputError(
                    f"settings {name}: {getattr(self, name)!r} is not one of {options}"
                )
        if self.friction_cone not in FRICTION_CONES:
            raise InputError(
                f"settings friction_cone: {self.friction_cone!r} is not one of {FRICTION_CONES}"
            )
        for part in (self.servo, self.contacts):
            for f in fields(part):
                number(f"settings {f.name}", getattr(part, f.name), 0.0, 1e4)
        number("settings saturation_error", self.servo.saturation_error, 1e-3, 1.0)
        number("settings gear_efficiency", self.servo.gear_efficiency, 0.05, 1.0)
        for name in ("stiffness_scale", "torque_scale"):
            number(f"settings {name}", getattr(self.servo, name), 1e-3, 100.0)
        ratio = self.control_dt / self.timestep
        if abs(ratio - round(ratio)) > 1e-9:
            raise InputError(
                f"timestep {self.timestep} s must divide the control period {self.control_dt} s"
            )

    @property
    def substeps(self) -> int:
        return round(self.control_dt / self.timestep)

    @property
    def control_ticks(self) -> int:
        return round(self.episode_s / self.control_dt)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> SimSettings:
        """Inverse of :meth:`to_dict`; unknown or missing keys are refused by name."""
        if not isinstance(data, dict):
            raise InputError("settings must be a map")
        try:
            top = _only(data, cls, "settings")
            top["servo"] = Servo(**_only(data.get("servo", {}), Servo, "settings.servo"))
            top["contacts"] = Contacts(
                **_only(data.get("contacts", {}), Contacts, "settings.contacts")
            )
            settings = cls(**top)
        except TypeError as exc:
            raise InputError(f"settings: {exc}") from None
        return settings

    def settings_id(self) -> str:
        """Short stable hash of every setting that changes a fitness."""
        return content_id(self.to_dict())

    def with_(self, **changes: Any) -> SimSettings:
        return replace(self, **changes)


def _only(data: Any, cls: type, where: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise InputError(f"{where} must be a map")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InputError(f"{where}: unknown key {unknown[0]!r}")
    return {k: v for k, v in data.items() if k not in ("servo", "contacts") or where != "settings"}


def default_settings(engine: str) -> SimSettings:
    """The settings a run uses unless told otherwise: the fastest whose physics stays
    within the documented tolerances of a fine reference (``dualsim-lab bench settings``)."""
    if engine == Engine.BULLET:
        return SimSettings(Engine.BULLET, timestep=0.005, solver_iterations=10)
    if engine == Engine.MUJOCO:
        # The elliptic cone is Coulomb's, as PyBullet's implicit cone friction is.
        return SimSettings(
            Engine.MUJOCO,
            timestep=0.005,
            solver_iterations=20,
            integrator="euler",
            friction_cone="elliptic",
        )
    raise InputError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
