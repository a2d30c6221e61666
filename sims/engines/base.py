"""The interface every physics engine adapter implements for the kick task.

Like dm_control's physics/task split: an adapter loads the world once, resets
it, steps it and exposes named read-outs; it knows nothing of falls or fitness.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, TypedDict

import numpy as np

from models.errors import InputError
from models.robot.actuators import ServoModel, joint_inertias, servo_model, unstable_joints
from models.robot.body import Contacts, StartPose, World
from models.task.scenario import Scenario
from models.task.settings import Servo, SimSettings, default_settings


class Camera(TypedDict):
    target: tuple[float, float, float]
    distance: float
    azimuth_deg: float
    elevation_deg: float
    fov_deg: float


#: The side camera both engines render from: it looks at the kicking (right) side.
CAMERA: Camera = {
    "target": (0.15, 0.0, 0.22),
    "distance": 1.3,
    "azimuth_deg": 90.0,
    "elevation_deg": -12.0,
    "fov_deg": 45.0,
}


class Engine(Protocol):
    name: str
    settings: SimSettings
    #: Physics steps taken since reset, and the wall time spent stepping: the servo law and
    #: the engine's own step, what bare stepping of the same model costs.
    steps: int
    physics_s: float

    def reset(self, scenario: Scenario) -> None:
        """Back to the start pose with the scenario's perturbations applied."""

    def control(self, targets: np.ndarray) -> None:
        """Advance one control period with the 24 servo references ``targets``: every
        physics step, the servo law (:mod:`models.robot.actuators`) turns the reference
        and the measured joints into torques."""

    def torso_rotation(self) -> np.ndarray:
        """Torso link frame (not its inertial frame) in the world, 3x3."""

    def torso_up_z(self) -> float:
        """World z component of the torso's z axis (cos of its tilt); cheap, every tick."""

    def torso_position(self) -> np.ndarray: ...

    def com_position(self) -> np.ndarray:
        """The whole robot's centre of mass in the world (m), ball excluded."""

    def ball_position(self) -> np.ndarray: ...

    def place_ball(self, scenario: Scenario) -> None:
        """The ball at rest on its start spot (with the scenario's offset), the robot as it
        is: what the person beside a robot does between two plays."""

    def joint_angles(self) -> np.ndarray:
        """Measured angles of the 24 modelled joints, genome order."""

    def ground_contacts(self) -> set[str]:
        """Names of the robot links touching the ground now."""

    def off_feet_contact(self) -> str:
        """A robot link other than the two feet touching the ground now, or "": the fall
        rule's contact half, asked every control tick, so each engine answers it lean."""

    def joint_torques(self) -> np.ndarray:
        """The 24 servo torques (N m, genome order) of the last physics step: what each
        motor drove, for the mock robot's motor currents and temperatures."""

    def sole_contacts(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per foot link (:data:`~models.robot.body.FOOT_LINKS`), its contacts with the floor
        now: their points in the foot's link frame (n, 3; m) and normal forces (n; N), for
        the mock robot's foot pressure sensors."""

    def support_points(self) -> np.ndarray:
        """The feet's contacts with the floor now, in the world frame (n, 3; m): the
        support polygon's corners, for an episode's support margin."""

    def link_masses(self) -> dict[str, float]:
        """Mass in effect per robot link (after the scenario's changes)."""

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits (rad) of the 24 joints as the engine holds them."""

    def effective_friction(self) -> Contacts:
        """The friction in effect at each kind of contact, worked out from the engine's own
        parameters by its own rule for combining two surfaces."""

    def render(self, width: int, height: int) -> np.ndarray:
        """An RGB image (height, width, 3) from the side camera (:data:`CAMERA`)."""

    def close(self) -> None: ...


class Applied:
    """What of a scenario an engine has applied, so that a reset redoes only what changed:
    the model's changes (masses, friction, floor, gravity: ``apply``) when the scenario's
    model key differs, and the servo model when the servo in effect does."""

    def __init__(self, servo: Servo) -> None:
        self._servo_settings = self._servo_of = servo
        self._key: tuple | None = None
        self.servo = servo_model(servo)

    def take(self, scenario: Scenario, apply: Callable[[Scenario], None]) -> ServoModel:
        """Bring the engine to ``scenario``; returns the servo model to use."""
        key = scenario.model_key()
        if key != self._key:
            apply(scenario)
            self._key = key
        servo = scenario.servo(self._servo_settings)
        if servo != self._servo_of:
            self.servo, self._servo_of = servo_model(servo), servo
        return self.servo


def setup(
    engine: str, settings: SimSettings | None, world: World | None, start_q: np.ndarray | None
) -> tuple[SimSettings, World, StartPose]:
    """What every adapter starts from: its settings (the engine's defaults unless given),
    the world, and the start pose (StandInit unless another posture is given). A time
    step too long for the servo law to be stable on some joint is refused."""
    world = world or World()
    start = world.start_pose() if start_q is None else world.start_pose(start_q)
    settings = settings or default_settings(engine)
    servo = servo_model(settings.servo)
    inertia = joint_inertias(world.body, servo.armature, start.joints)
    shaky = unstable_joints(servo, inertia, settings.timestep)
    if shaky:
        raise InputError(
            f"settings timestep {settings.timestep:g} s: the servo of {', '.join(shaky)} would "
            "not be stable at that step (it is computed once per physics step); take a "
            "shorter one"
        )
    return settings, world, start
