"""The NAO joint servo, one law in physical units that every engine computes itself.

Each physics step, for the 24 joints at once (numpy), from the reference ``ref``, the
measured angle ``q`` and speed ``qd``::

    tau_m = kp (ref - q) - kd qd                         P on the error, back-EMF damping
    tau_m = clip(tau_m, +-min(cap, stall (1 - |qd| / w0)))   the motor's torque-speed line
    tau   = tau_m - b qd                                 viscous gear friction

and the joint carries the motor's rotor inertia reflected through the gearbox
(``armature = J_rotor N^2``).

Where the numbers come from (``nao-facts.json``, "actuators"): the V3.x motors page
gives the motors (RE-Max 24 for the legs, RE-Max 17 for the arms: no-load speed, stall
torque) and the reductions (A, B) of each joint type; the joint velocity limits of the
URDF are those no-load speeds through the reductions, which confirms the mapping. The
cap is the URDF's effort limit. **Estimated** (no source found): the gear efficiency
(0.7), the error at which the motor board gives full duty (0.1 rad; sets kp), the rotor
inertias (Maxon catalogue sizes of those motors), the gear friction, the head's motor
types (by their velocity limits, which match types 2-A and 2-B), and everything of the
wrists (no motor data: stall 1.2 x cap, the URDF's velocity limit, a small rotor).
``kd = stall / w0`` is the slope of the torque-speed line, so below saturation the law is
a voltage-driven DC motor. RHipYawPitch has its own servo tracking LHipYawPitch's
reference (one motor on the real robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from models.robot.body import Body, World
from models.robot.facts import nao_facts
from models.robot.joints import JOINTS
from models.robot.kinematics import link_frames
from models.task.settings import Servo

_RPM = 2 * math.pi / 60
#: Rotor inertia (kg m^2) of each motor: estimated from Maxon catalogue values of that size.
ROTOR_INERTIA = {"RE-Max 24": 4.4e-7, "RE-Max 17": 0.85e-7}
#: The V3.x motors page's joint types: (motor, reduction key).
TYPES = {
    "1A": ("RE-Max 24", "A"),
    "1B": ("RE-Max 24", "B"),
    "2A": ("RE-Max 17", "A"),
    "2B": ("RE-Max 17", "B"),
}
#: Joint (without its side) -> type; the head's two by their velocity limits (estimated).
JOINT_TYPES = {
    "HipYawPitch": "1A",
    "HipRoll": "1A",
    "AnkleRoll": "1A",
    "HipPitch": "1B",
    "KneePitch": "1B",
    "AnklePitch": "1B",
    "ShoulderPitch": "2A",
    "ElbowYaw": "2A",
    "HeadYaw": "2A",
    "ShoulderRoll": "2B",
    "ElbowRoll": "2B",
    "HeadPitch": "2B",
}
#: The wrists (estimated, no motor data): stall torque over the cap, and reflected inertia.
WRIST_STALL_OVER_CAP = 1.2
WRIST_ARMATURE = 3e-5
#: The wrists' gear friction relative to the others': their links are so light that the
#: common value would make explicit damping unstable at a 5 ms step (h b / I > 2).
WRIST_FRICTION_RATIO = 0.1


def _kind(name: str) -> str:
    return name if name.startswith("Head") else name[1:]


@dataclass(frozen=True)
class ServoModel:
    """Per-joint constants of the servo law (24 each, genome order)."""

    kp: np.ndarray  # N m / rad
    kd: np.ndarray  # N m s / rad
    stall: np.ndarray  # N m at the output
    omega0: np.ndarray  # rad/s, no-load speed at the output
    cap: np.ndarray  # N m
    armature: np.ndarray  # kg m^2, reflected rotor inertia
    friction: np.ndarray  # N m s / rad
    #: The torque-speed line's slope, -stall / w0 (derived, kept for the hot loop).
    slope: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "slope", -self.stall / self.omega0)

    def torque(
        self, ref: np.ndarray, q: np.ndarray, qd: np.ndarray, out: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint torques (24) of the law above, into ``out`` if given (an engine's control
        array): it runs every physics step, so it works in place."""
        limit = np.abs(qd)
        limit *= self.slope
        limit += self.stall
        np.maximum(limit, 0.0, out=limit)
        np.minimum(limit, self.cap, out=limit)
        tau = np.subtract(ref, q, out=out)
        tau *= self.kp
        tau -= self.kd * qd
        np.minimum(tau, limit, out=tau)
        limit *= -1.0
        np.maximum(tau, limit, out=tau)
        tau -= self.friction * qd
        return tau

    def scaled_stiffness(self, stiffness: np.ndarray) -> ServoModel:
        """NAOqi stiffness (0..1 per joint) scales the pull towards the reference."""
        return ServoModel(
            self.kp * stiffness,
            self.kd,
            self.stall,
            self.omega0,
            self.cap,
            self.armature,
            self.friction,
        )


def servo_model(servo: Servo) -> ServoModel:
    """The 24 joints' constants for the settings' servo (its estimates and scales)."""
    motors = nao_facts()["actuators"]["motor_doc_V3x"]
    n = len(JOINTS)
    stall, omega0, armature, friction = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for i, j in enumerate(JOINTS):
        kind = _kind(j.name)
        if kind == "WristYaw":
            stall[i] = WRIST_STALL_OVER_CAP * j.max_effort
            omega0[i] = j.max_velocity
            armature[i] = WRIST_ARMATURE
            friction[i] = servo.friction * WRIST_FRICTION_RATIO
            continue
        motor, reduction = TYPES[JOINT_TYPES[kind]]
        data = motors[motor]
        ratio = data["reductions"][reduction]
        stall[i] = servo.gear_efficiency * data["stall_torque_mNm"] / 1000 * ratio
        omega0[i] = data["no_load_rpm"] * _RPM / ratio
        armature[i] = ROTOR_INERTIA[motor] * ratio**2
        friction[i] = servo.friction
    caps = np.array([j.max_effort for j in JOINTS])
    return ServoModel(
        kp=servo.stiffness_scale * stall / servo.saturation_error,
        kd=servo.damping_scale * stall / omega0,
        stall=servo.torque_scale * stall,
        omega0=omega0,
        cap=servo.torque_scale * caps,
        armature=servo.armature_scale * armature,
        friction=friction,
    )


def rotor_disc(axis: tuple[float, float, float], armature: float) -> np.ndarray:
    """The rotor inertia as a thin disc on the joint's child link (3x3, link axes): ``a``
    about the joint axis, ``a / 2`` about the two others, the least that keeps a valid
    inertia tensor. How an engine without joint armature (PyBullet) carries it: unlike a
    true armature it also loads every joint above and the base."""
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    return armature * (0.5 * np.outer(u, u) + 0.5 * np.eye(3))


def with_rotor_discs(world: World, armature: np.ndarray) -> World:
    """The world with each joint's rotor inertia added to its child link as a massless disc
    (:func:`rotor_disc`; a massless body's inertia is the same about any point)."""
    links = dict(world.body.links)
    for j, a in zip(world.body.joints, armature, strict=True):
        link = links[j.child]
        links[j.child] = replace(link, inertia=link.inertia + rotor_disc(j.axis, float(a)))
    return replace(world, body=Body(links, world.body.joints))


def joint_inertias(body: Body, armature: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Each joint's inertia about its own axis (kg m^2) at pose ``q``: its subtree's links
    (their inertia and mass about the axis) and its rotor, all other joints held."""
    frames = link_frames(q)
    children: dict[str, list[str]] = {}
    for j in body.joints:
        children.setdefault(j.parent, []).append(j.child)
    out = np.zeros(len(body.joints))
    for i, j in enumerate(body.joints):
        axis_world = frames[j.child].rotation @ (np.asarray(j.axis) / np.linalg.norm(j.axis))
        origin = frames[j.child].position
        todo, total = [j.child], float(armature[i])
        while todo:
            name = todo.pop()
            todo += children.get(name, [])
            link, frame = body.links[name], frames[name]
            inertia = frame.rotation @ link.inertia @ frame.rotation.T
            arm = np.cross(frame.apply(link.com) - origin, axis_world)
            total += float(axis_world @ inertia @ axis_world) + link.mass * float(arm @ arm)
        out[i] = total
    return out


def unstable_joints(model: ServoModel, inertia: np.ndarray, step: float) -> list[str]:
    """Joints whose servo, computed explicitly once per physics step of ``step`` seconds,
    would not be stable on the inertia it drives: the damping (back-EMF and friction)
    needs ``step (kd + b) / I < 2`` and the stiffness ``step^2 kp / I < 4`` (explicit
    integration of a damped spring), both with a margin of 10 %."""
    damping = step * (model.kd + model.friction) / inertia
    stiffness = step**2 * model.kp / inertia
    bad = (damping >= 0.9 * 2.0) | (stiffness >= 0.9 * 4.0)
    return [j.name for j, b in zip(JOINTS, bad, strict=True) if b]
