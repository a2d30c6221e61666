"""MuJoCo adapter: the validator engine (the paper validated in Webots with ODE)."""

from __future__ import annotations

import time

import mujoco
import numpy as np

from models.robot.body import FOOT_LINKS, Contacts, World
from models.robot.joints import JOINT_NAMES
from models.robot.mjcf import (
    ball_ground_friction,
    ball_robot_friction,
    floor_contact,
    ground_friction,
    mjcf,
)
from models.task.scenario import Scenario
from models.task.settings import SimSettings
from models.vocab import Engine
from sims.engines.base import CAMERA, Applied, setup

CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}


class MujocoEngine:
    name: str = Engine.MUJOCO

    def __init__(
        self,
        settings: SimSettings | None = None,
        world: World | None = None,
        start_q: np.ndarray | None = None,
    ) -> None:
        self.settings, self.world, self._start = setup(self.name, settings, world, start_q)
        self.model = mujoco.MjModel.from_xml_string(mjcf(self.world, self._start, self.settings))
        self.data = mujoco.MjData(self.model)
        m = self.model
        name = lambda kind, i: mujoco.mj_id2name(m, kind, i)  # noqa: E731
        self._key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "start")
        self._torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
        self._ball = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
        ball_joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball")
        self._ball_qpos = m.jnt_qposadr[ball_joint]
        self._ball_dof = m.jnt_dofadr[ball_joint]
        self._ground = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ground")
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self._qpos = _as_slice(m.jnt_qposadr[ids])
        self._dof = _as_slice(m.jnt_dofadr[ids])
        # The joints' angles, speeds and torques as views into MuJoCo's own arrays (fixed
        # for the data's life): the servo reads and writes them every physics step.
        self._views = (self.data.qpos[self._qpos], self.data.qvel[self._dof], self.data.ctrl)
        first = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "ground/robot")]
        self._ground_counts = self.data.sensordata[first : first + 3]
        self._up_z = self.data.xmat[self._torso, 8:9]  # a view: the torso z axis's world z
        self._applied = Applied(self.settings.servo)
        self.servo = self._applied.servo
        self._substeps = self.settings.substeps
        actuators = [name(mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
        if actuators != list(JOINT_NAMES):
            raise RuntimeError(f"MJCF actuator order {actuators} is not the joint order")
        self._robot_bodies = {
            i: name(mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, m.nbody) if i != self._ball
        }
        self._geom_link = [self._robot_bodies.get(int(b), "") for b in m.geom_bodyid]
        self._off_feet = [bool(link) and link not in FOOT_LINKS for link in self._geom_link]
        self._feet = {
            link: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link) for link in FOOT_LINKS
        }
        self._force = np.zeros(6)  # mj_contactForce's output, reused
        self._base_mass = m.body_mass.copy()
        self._base_inertia = m.body_inertia.copy()
        self._base_ipos = m.body_ipos.copy()
        self.steps = 0
        self.physics_s = 0.0
        self._renderer: mujoco.Renderer | None = None

    def reset(self, scenario: Scenario) -> None:
        m, d = self.model, self.data
        self.servo = self._applied.take(scenario, self._apply)
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        d.qpos[self._ball_qpos : self._ball_qpos + 2] += scenario.ball_offset
        mujoco.mj_forward(m, d)
        self.steps = 0
        self.physics_s = 0.0

    def place_ball(self, scenario: Scenario) -> None:
        m, d, q, v = self.model, self.data, self._ball_qpos, self._ball_dof
        d.qpos[q : q + 7] = m.key_qpos[self._key, q : q + 7]
        d.qpos[q : q + 2] += scenario.ball_offset
        d.qvel[v : v + 6] = 0.0
        mujoco.mj_forward(m, d)

    def _apply(self, scenario: Scenario) -> None:
        """Write the scenario's masses, centres of mass, friction (and its cone), floor and
        gravity."""
        m, d = self.model, self.data
        names = list(self._robot_bodies.values())
        factors = scenario.link_mass_factors(names)
        offsets = scenario.com_offsets(names)
        for i, link in self._robot_bodies.items():
            m.body_mass[i] = self._base_mass[i] * factors[link]
            m.body_inertia[i] = self._base_inertia[i] * factors[link]
            m.body_ipos[i] = self._base_ipos[i] + offsets[link]
        contacts = scenario.contacts(self.settings.contacts)
        m.geom_friction[self._ground] = ground_friction(contacts)
        m.pair_friction[0] = ball_ground_friction(contacts)
        m.pair_friction[1:] = ball_robot_friction(contacts)
        solref, solimp = floor_contact(
            scenario.floor_stiffness,
            scenario.floor_damping,
            float(sum(m.body_mass[i] for i in self._robot_bodies)),
        )
        m.geom_solref[self._ground], m.geom_solimp[self._ground] = solref, solimp
        m.pair_solref[0], m.pair_solimp[0] = solref, solimp
        m.opt.gravity[:] = scenario.gravity()
        m.opt.cone = CONES[scenario.cone(self.settings.friction_cone, "pyramidal")]
        mujoco.mj_setConst(m, d)

    def control(self, targets: np.ndarray) -> None:
        m, d, torque, step = self.model, self.data, self.servo.torque, mujoco.mj_step
        q, qd, ctrl = self._views
        t0 = time.perf_counter()
        for _ in range(self._substeps):
            torque(targets, q, qd, out=ctrl)
            step(m, d)
        self.physics_s += time.perf_counter() - t0
        self.steps += self._substeps

    def torso_rotation(self) -> np.ndarray:
        return self.data.xmat[self._torso].reshape(3, 3).copy()

    def torso_up_z(self) -> float:
        return self._up_z.item()

    def torso_position(self) -> np.ndarray:
        return self.data.xpos[self._torso].copy()

    def com_position(self) -> np.ndarray:
        return self.data.subtree_com[self._torso].copy()

    def ball_position(self) -> np.ndarray:
        return self.data.xpos[self._ball].copy()

    def joint_angles(self) -> np.ndarray:
        return self.data.qpos[self._qpos].copy()

    def ground_contacts(self) -> set[str]:
        n = self.data.ncon
        if n == 0:
            return set()
        ground, links = self._ground, self._geom_link
        touching = set()
        for a, b in self.data.contact.geom[:n].tolist():  # a plain loop beats numpy for ~10
            if a == ground:
                touching.add(links[b])
            elif b == ground:
                touching.add(links[a])
        touching.discard("")  # the ball
        return touching

    def off_feet_contact(self) -> str:
        counts = self._ground_counts
        if counts[0] <= counts[1] + counts[2]:  # every robot contact with the ground a foot's
            return ""
        n = self.data.ncon
        ground, links, off = self._ground, self._geom_link, self._off_feet
        for a, b in self.data.contact.geom[:n].tolist():
            if a == ground and off[b]:
                return links[b]
            if b == ground and off[a]:
                return links[a]
        return ""

    def joint_torques(self) -> np.ndarray:
        return self.data.actuator_force.copy()

    def sole_contacts(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """The feet's contacts with the ground; ``mj_contactForce`` gives each in its contact
        frame, whose first axis is the normal."""
        m, d, force = self.model, self.data, self._force
        contact = d.contact
        out = {}
        for link, rows in self._foot_contacts().items():
            normal = np.empty(len(rows))
            for k, i in enumerate(rows):
                mujoco.mj_contactForce(m, d, i, force)
                normal[k] = force[0]
            body = self._feet[link]
            at = contact.pos[rows].reshape(-1, 3) - d.xpos[body]
            out[link] = (at @ d.xmat[body].reshape(3, 3), normal)
        return out

    def support_points(self) -> np.ndarray:
        rows = [i for found in self._foot_contacts().values() for i in found]
        return self.data.contact.pos[rows].reshape(-1, 3).copy()

    def _foot_contacts(self) -> dict[str, list[int]]:
        """Per foot link, the indices of its contacts with the ground now."""
        d, ground, links = self.data, self._ground, self._geom_link
        found: dict[str, list[int]] = {link: [] for link in FOOT_LINKS}
        for i, (a, b) in enumerate(d.contact.geom[: d.ncon].tolist()):
            rows = found.get(links[b] if a == ground else links[a] if b == ground else "")
            if rows is not None:
                rows.append(i)
        return found

    def link_masses(self) -> dict[str, float]:
        return {link: float(self.model.body_mass[i]) for i, link in self._robot_bodies.items()}

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        rng = self.model.jnt_range[ids]
        return rng[:, 0].copy(), rng[:, 1].copy()

    def effective_friction(self) -> Contacts:
        """Robot-ground contacts take the priority geom's (the ground's) friction; ball
        contacts are explicit pairs with their own. Reports what those parameters give,
        and refuses if the robot-ball pairs disagree among themselves."""
        m = self.model
        robot_geoms = [g for g in range(m.ngeom) if self._geom_link[g]]
        if any(m.geom_priority[g] >= m.geom_priority[self._ground] for g in robot_geoms):
            raise RuntimeError("a robot geom does not yield to the ground's friction")
        ball_robot = {tuple(row) for row in m.pair_friction[1:]}
        if len(ball_robot) != 1:
            raise RuntimeError(f"ball-robot pairs carry different frictions: {sorted(ball_robot)}")
        c = Contacts(
            robot_ground=float(m.geom_friction[self._ground, 0]),
            ball_ground=float(m.pair_friction[0, 0]),
            ball_rolling=float(m.pair_friction[0, 3]),
        )
        (row,) = ball_robot
        if not np.allclose(row, ball_robot_friction(c)):
            raise RuntimeError(f"ball-robot pair friction {row} is not the product rule")
        return c

    def render(self, width: int, height: int) -> np.ndarray:
        if (
            self._renderer is None
            or self._renderer.width != width
            or self._renderer.height != height
        ):
            self._renderer = mujoco.Renderer(self.model, height, width)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = CAMERA["target"]
        cam.distance = CAMERA["distance"]
        cam.azimuth = CAMERA["azimuth_deg"]
        cam.elevation = CAMERA["elevation_deg"]
        self._renderer.update_scene(self.data, cam)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Nothing to release: the model and data are plain memory."""

    def __enter__(self) -> MujocoEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A run of consecutive addresses as a slice (a view, no copy, every physics step)."""
    if (np.diff(index) == 1).all():
        return slice(int(index[0]), int(index[-1]) + 1)
    return index
