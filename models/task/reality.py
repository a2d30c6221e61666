"""The "reality" profiles: the world the mock robot runs and the gate's study scores.

A reality that is the validator plus mild noise only repeats the validator's
verdict, so each profile differs from both evaluators in structure: servos
with latency, gear play and less torque, a soft spring-damper floor, another
friction cone, a lower carpet friction (the paper blames its remaining
transfer failures on floor friction), a ball that rolls less freely, link
masses off by a seeded few percent, a different time step, and noisy sensors.
There is one profile per engine family, and the study reports both.
"""

from __future__ import annotations

from dataclasses import dataclass

from models.errors import InputError
from models.robot.body import Contacts
from models.task.scenario import Scenario
from models.task.settings import Servo, SimSettings, default_settings

FAMILIES = ("mujoco", "bullet")
REALITY_TIMESTEP = {"mujoco": 0.001, "bullet": 0.0025}


@dataclass(frozen=True)
class Reality:
    name: str
    settings: SimSettings
    scenario: Scenario
    #: Standard deviation of the joint encoders (rad) and of the IMU angles (rad).
    joint_noise: float
    imu_noise: float


def reality(family: str = "mujoco", seed: int = 0) -> Reality:
    """The documented default reality built on ``family``'s engine; ``seed`` draws its
    per-link mass errors."""
    if family not in FAMILIES:
        raise InputError(f"reality family must be one of {', '.join(FAMILIES)}, got {family!r}")
    base = default_settings(family)
    servo = Servo(
        stiffness_scale=0.6,
        damping_scale=1.5,
        torque_scale=0.8,
        armature_scale=2.0,
        friction=base.servo.friction * 2,
        backlash=0.015,
    )
    settings = base.with_(
        # Finer than the evaluators' (and fine enough for the stiff damping of its floor).
        timestep=REALITY_TIMESTEP[family],
        integrator="implicitfast",
        solver_iterations=base.solver_iterations * 2,
        servo=servo,
        contacts=Contacts(robot_ground=0.7, ball_ground=0.35, ball_rolling=0.004),
        contact_stiffness=2.0e5,
        contact_damping=1.5e3,
        friction_cone="elliptic" if family == "mujoco" else "pyramidal",
    )
    scenario = Scenario(mass_scale=1.03, mass_jitter=0.05, latency=0.03, seed=seed)
    return Reality(f"reality-{family}", settings, scenario, joint_noise=0.002, imu_noise=0.005)
