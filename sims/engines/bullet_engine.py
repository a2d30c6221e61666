"""PyBullet adapter: the primary engine (the paper evolved in V-REP with Bullet).

Known traps handled here: PyBullet reports a base's inertial frame, not its
link frame; links without an inertial would get 1 kg (every link has one);
``restoreState`` does not restore dynamics, so masses and friction are set on
every reset, nor does it clear the contact points the last episode left (an
episode would depend on the one before: they are dropped first); the default
link damping (0.04) is switched off, as MuJoCo has none.
"""

from __future__ import annotations

import operator
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np
import pybullet

from models.errors import InputError
from models.robot.actuators import with_rotor_discs
from models.robot.body import FOOT_LINKS, Contacts, World
from models.robot.joints import JOINT_NAMES
from models.robot.urdf import world_urdfs
from models.task.scenario import Scenario
from models.task.settings import SimSettings
from models.vocab import Engine
from sims.engines.base import CAMERA, Applied, setup

#: Height (m) the bodies are parked at between episodes, far from each other and the floor.
PARK_Z = 1000.0
#: Contacts of a standing robot with the floor: the four corners of each sole.
SOLE_CORNERS = 8
TORQUE = pybullet.TORQUE_CONTROL
#: A joint state's angle and speed (getJointStates gives tuples, one per joint).
_ANGLE, _SPEED = operator.itemgetter(0), operator.itemgetter(1)


class BulletEngine:
    name: str = Engine.BULLET

    def __init__(
        self,
        settings: SimSettings | None = None,
        world: World | None = None,
        start_q: np.ndarray | None = None,
    ) -> None:
        self.settings, self.world, self._start = setup(self.name, settings, world, start_q)
        self._cid = pybullet.connect(pybullet.DIRECT)
        self._p = p = _Client(self._cid)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.settings.timestep,
            numSolverIterations=self.settings.solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
        )
        p.setGravity(0, 0, -9.81)
        self._applied = Applied(self.settings.servo)
        self.servo = self._applied.servo
        self._substeps = self.settings.substeps
        # PyBullet has no joint armature: the rotor inertia rides on the child links.
        with_rotors = with_rotor_discs(self.world, self.servo.armature)
        with tempfile.TemporaryDirectory(prefix="dualsim-urdf-") as tmp:
            paths = {}
            for part, text in world_urdfs(with_rotors).items():
                paths[part] = Path(tmp) / f"{part}.urdf"
                paths[part].write_text(text)
            # Each floor twice: the feet collide with the first only, the rest of the robot
            # with the second only (a contact there is the fall rule's, and an empty query
            # is cheap). A rigid pair and a sprung pair (a contact stiffness, once set, cannot
            # be taken back): the scenario says which one the robot and the ball meet.
            floors = [p.loadURDF(str(paths["ground"]), useFixedBase=True) for _ in range(4)]
            self._floors = {False: (floors[0], floors[1]), True: (floors[2], floors[3])}
            self._ground, self._fall_floor = self._floors[False]
            self._robot = p.loadURDF(
                str(paths["robot"]),
                basePosition=self._start.torso.position.tolist(),
                baseOrientation=_xyzw(self._start.torso_quat_wxyz),
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            )
            self._ball = p.loadURDF(str(paths["ball"]), basePosition=self._start.ball.tolist())
        self._link_names = {-1: p.getBodyInfo(self._robot)[0].decode()}
        joint_index = {}
        for i in range(p.getNumJoints(self._robot)):
            info = p.getJointInfo(self._robot, i)
            joint_index[info[1].decode()] = i
            self._link_names[i] = info[12].decode()
        self._joints = [joint_index[n] for n in JOINT_NAMES]
        self._zeros = [0.0] * len(self._joints)
        self._link_index = {v: k for k, v in self._link_names.items()}
        self._links = sorted(k for k in self._link_names if k >= 0)
        self._foot_links = [self._link_index[n] for n in FOOT_LINKS]
        self._feet = frozenset(self._foot_links)
        self._use_floors(sprung=False)
        for floor in floors[1:]:
            p.changeVisualShape(floor, -1, rgbaColor=[0, 0, 0, 0])
        info = p.getDynamicsInfo(self._robot, -1)
        self._base_inertial_pos = np.array(info[3])
        self._base_inertial_rot = np.array(p.getMatrixFromQuaternion(info[4])).reshape(3, 3)
        self._up_row = tuple(float(v) for v in self._base_inertial_rot[2])
        self._base_pose = p.getBasePositionAndOrientation
        self._base_dynamics = {
            link: (p.getDynamicsInfo(self._robot, link)[0], p.getDynamicsInfo(self._robot, link)[2])
            for link in self._link_names
        }
        masses = np.array([m for m, _ in self._base_dynamics.values()])
        self._mass_weights = masses / masses.sum()
        for link in self._link_names:
            p.changeDynamics(self._robot, link, linearDamping=0.0, angularDamping=0.0)
        for j in self._joints:  # damping is in the servo's torque, as in every engine
            p.changeDynamics(self._robot, j, jointDamping=0.0)
        p.changeDynamics(self._ball, -1, linearDamping=0.0, angularDamping=0.0)
        for j, q in zip(self._joints, self._start.joints, strict=True):
            p.resetJointState(self._robot, j, q)
        self._motors_off()
        self._torques = np.zeros(len(self._joints))
        self._coloured = False
        self._saved = p.saveState()
        self.steps = 0
        self.physics_s = 0.0

    def reset(self, scenario: Scenario) -> None:
        p = self._p
        # restoreState leaves the last episode's contact points in the manifolds (the saved
        # state has none to put back), and their order changes how the solver visits the
        # next contacts: park the bodies apart and let one collision pass drop them all.
        p.resetBasePositionAndOrientation(self._robot, [0.0, 0.0, PARK_Z], [0, 0, 0, 1])
        p.resetBasePositionAndOrientation(self._ball, [0.0, 0.0, 2 * PARK_Z], [0, 0, 0, 1])
        p.performCollisionDetection()
        p.restoreState(self._saved)
        self.servo = self._applied.take(scenario, self._apply)
        self.place_ball(scenario)
        self._motors_off()
        self._torques = np.zeros(len(self._joints))
        self.steps = 0
        self.physics_s = 0.0

    def _use_floors(self, sprung: bool) -> None:
        """Let the robot and the ball meet the rigid floors or the sprung ones."""
        p = self._p
        for kind, (ground, fall) in self._floors.items():
            on = kind == sprung
            for link in self._link_names:
                touches = ground if link in self._feet else fall
                p.setCollisionFilterPair(
                    self._robot, ground, link, -1, int(on and ground == touches)
                )
                p.setCollisionFilterPair(self._robot, fall, link, -1, int(on and fall == touches))
            p.setCollisionFilterPair(self._ball, ground, -1, -1, int(on))
            p.setCollisionFilterPair(self._ball, fall, -1, -1, 0)
        self._ground, self._fall_floor = self._floors[sprung]

    def place_ball(self, scenario: Scenario) -> None:
        ball = self._start.ball + np.array([*scenario.ball_offset, 0.0])
        self._p.resetBasePositionAndOrientation(self._ball, ball.tolist(), [0, 0, 0, 1])
        self._p.resetBaseVelocity(self._ball, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    def _apply(self, scenario: Scenario) -> None:
        """Masses, friction (and its cone), the floor and gravity (``restoreState`` leaves
        dynamics as they were set). A centre-of-mass offset would need the robot loaded
        anew."""
        if scenario.com_jitter:
            raise InputError(
                "scenario com_jitter: PyBullet cannot move a link's centre of mass without "
                "loading the robot anew; give it to a MuJoCo stage"
            )
        p = self._p
        factors = scenario.link_mass_factors(list(self._link_index))
        masses = []
        for link, (mass, inertia) in self._base_dynamics.items():
            f = factors[self._link_names[link]]
            p.changeDynamics(
                self._robot, link, mass=mass * f, localInertiaDiagonal=[v * f for v in inertia]
            )
            masses.append(mass * f)
        self._mass_weights = np.array(masses) / sum(masses)
        contacts = scenario.contacts(self.settings.contacts)
        for link in self._link_names:
            p.changeDynamics(self._robot, link, lateralFriction=contacts.robot_ground)
        p.changeDynamics(
            self._ball,
            -1,
            lateralFriction=contacts.ball_ground,
            rollingFriction=contacts.ball_rolling,
        )
        sprung = scenario.floor_stiffness > 0
        if sprung:  # the weight rests on the soles' eight corners: the spring shared out
            damping = scenario.floor_damping or 2 * (scenario.floor_stiffness * sum(masses)) ** 0.5
            for floor in self._floors[True]:
                p.changeDynamics(
                    floor,
                    -1,
                    contactStiffness=scenario.floor_stiffness / SOLE_CORNERS,
                    contactDamping=damping / SOLE_CORNERS,
                )
        self._use_floors(sprung)
        p.setGravity(*scenario.gravity())
        # Bullet's implicit cone is its default; "pyramidal" asks for the pyramid.
        cone = scenario.cone(self.settings.friction_cone, "elliptic")
        p.setPhysicsEngineParameter(enableConeFriction=int(cone == "elliptic"))

    def _motors_off(self) -> None:
        """Torque mode: PyBullet's own velocity motors would hold every joint."""
        self._p.setJointMotorControlArray(
            self._robot, self._joints, pybullet.VELOCITY_CONTROL, forces=self._zeros
        )

    def control(self, targets: np.ndarray) -> None:
        p, robot, joints, servo = self._p, self._robot, self._joints, self.servo
        states, command, step = p.getJointStates, p.setJointMotorControlArray, p.stepSimulation
        t0 = time.perf_counter()
        n = len(joints)
        for _ in range(self._substeps):
            s = states(robot, joints)
            q, qd = np.fromiter(map(_ANGLE, s), float, n), np.fromiter(map(_SPEED, s), float, n)
            self._torques = servo.torque(targets, q, qd)
            command(robot, joints, TORQUE, forces=self._torques.tolist())
            step()
        self.physics_s += time.perf_counter() - t0
        self.steps += self._substeps

    def _torso_frame(self) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = self._p.getBasePositionAndOrientation(self._robot)
        r_inertial = np.array(self._p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        rot = r_inertial @ self._base_inertial_rot.T
        return rot, np.array(pos) - rot @ self._base_inertial_pos

    def torso_rotation(self) -> np.ndarray:
        return self._torso_frame()[0]

    def torso_up_z(self) -> float:
        x, y, z, w = self._base_pose(self._robot)[1]
        a, b, c = self._up_row  # link z-z = (inertial row z) . (local inertial row z)
        return 2 * (x * z - w * y) * a + 2 * (y * z + w * x) * b + (1 - 2 * (x * x + y * y)) * c

    def torso_position(self) -> np.ndarray:
        return self._torso_frame()[1]

    def com_position(self) -> np.ndarray:
        """Links' centres of mass (PyBullet's link world positions are theirs), weighted."""
        base = self._p.getBasePositionAndOrientation(self._robot)[0]
        links = [s[0] for s in self._p.getLinkStates(self._robot, self._links)]
        return self._mass_weights @ np.array([base, *links])

    def ball_position(self) -> np.ndarray:
        return np.array(self._p.getBasePositionAndOrientation(self._ball)[0])

    def joint_angles(self) -> np.ndarray:
        return np.array([s[0] for s in self._p.getJointStates(self._robot, self._joints)])

    def off_feet_contact(self) -> str:
        points = self._p.getContactPoints(bodyA=self._robot, bodyB=self._fall_floor)
        return self._link_names[points[0][3]] if points else ""

    def ground_contacts(self) -> set[str]:
        get = self._p.getContactPoints
        points = [*get(bodyA=self._robot, bodyB=self._ground)]
        points += get(bodyA=self._robot, bodyB=self._fall_floor)
        return {self._link_names[c[3]] for c in points}

    def joint_torques(self) -> np.ndarray:
        return self._torques.copy()

    def sole_contacts(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Contacts with the feet's own floor (only the feet touch it), each in its link's
        frame (PyBullet's link frame, not its inertial one: ``getLinkState``'s 5th, 6th)."""
        p, robot = self._p, self._robot
        points = p.getContactPoints(bodyA=robot, bodyB=self._ground)
        frames = p.getLinkStates(robot, self._foot_links)
        out = {}
        for link, state in zip(self._foot_links, frames, strict=True):
            mine = [c for c in points if c[3] == link]
            at = np.array([c[5] for c in mine]).reshape(-1, 3)
            rot = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            out[self._link_names[link]] = (
                (at - state[4]) @ rot,
                np.array([c[9] for c in mine]),
            )
        return out

    def support_points(self) -> np.ndarray:
        feet = set(self._foot_links)
        points = self._p.getContactPoints(bodyA=self._robot, bodyB=self._ground)
        return np.array([c[5] for c in points if c[3] in feet], dtype=float).reshape(-1, 3)

    def link_masses(self) -> dict[str, float]:
        return {
            name: self._p.getDynamicsInfo(self._robot, link)[0]
            for link, name in self._link_names.items()
        }

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        info = [self._p.getJointInfo(self._robot, j) for j in self._joints]
        return np.array([i[8] for i in info]), np.array([i[9] for i in info])

    def effective_friction(self) -> Contacts:
        """PyBullet multiplies the two lateral frictions; rolling is the cross sum."""
        ground = self._p.getDynamicsInfo(self._ground, -1)
        ball = self._p.getDynamicsInfo(self._ball, -1)
        robot = {self._p.getDynamicsInfo(self._robot, link)[1] for link in self._link_names}
        if len(robot) != 1:
            raise RuntimeError(f"robot links carry different frictions: {sorted(robot)}")
        (robot_mu,) = robot
        return Contacts(
            robot_ground=robot_mu * ground[1],
            ball_ground=ball[1] * ground[1],
            ball_rolling=ball[6] * ground[1] + ground[6] * ball[1],
        )

    def render(self, width: int, height: int) -> np.ndarray:
        """PyBullet's software renderer: no display or OpenGL needed."""
        t = CAMERA["target"]
        view = pybullet.computeViewMatrixFromYawPitchRoll(
            t, CAMERA["distance"], CAMERA["azimuth_deg"] - 90, CAMERA["elevation_deg"], 0, 2
        )
        proj = pybullet.computeProjectionMatrixFOV(CAMERA["fov_deg"], width / height, 0.05, 20)
        if not self._coloured:  # pictures only: the same carpet green as the MJCF
            self._p.changeVisualShape(self._ground, -1, rgbaColor=[0.27, 0.52, 0.27, 1])
            self._coloured = True
        _, _, rgba, _, _ = self._p.getCameraImage(
            width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def close(self) -> None:
        if self._cid is not None:
            pybullet.disconnect(physicsClientId=self._cid)
            self._cid = None

    def __enter__(self) -> BulletEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Client:
    """``pybullet.f(..., physicsClientId=cid)`` as ``client.f(...)``, bound once per name
    (PyBullet's own BulletClient re-inspects the function on every call)."""

    def __init__(self, cid: int) -> None:
        self._cid = cid

    def __getattr__(self, name: str):
        bound = partial(getattr(pybullet, name), physicsClientId=self._cid)
        setattr(self, name, bound)
        return bound


def _xyzw(wxyz: np.ndarray) -> list[float]:
    w, x, y, z = wxyz
    return [x, y, z, w]
