"""One description of the NAO body and its world, from which URDF and MJCF are generated.

Masses, centres of mass and inertias are the published ones (``nao-facts.json``,
inertia about the CoM). Collision shapes are primitives after B-Human's V6
simulation model, simplified; the sole box is 0.16 x 0.08 m (estimated: no
source confirmed the sole size). The robot does not collide with itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from models.robot.facts import nao_facts
from models.robot.joints import JOINTS, STAND_INIT, Joint
from models.robot.kinematics import Frame, link_frames, rotation_to_quat_wxyz

#: Ankle to sole (doc value for V3.3+, also B-Human V6); the URDFs use 45.11 mm.
FOOT_HEIGHT = nao_facts()["link_lengths_mm"]["doc_values"]["FootHeight"] / 1000.0
FOOT_LINKS = ("l_ankle", "r_ankle")
TORSO = "torso"


@dataclass(frozen=True)
class Geom:
    """A collision primitive in its link's frame. ``size``: box full extents (x, y, z);
    sphere (radius,); capsule (radius, length) along the local z axis before ``rpy``."""

    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Link:
    name: str
    mass: float
    com: tuple[float, float, float]
    inertia: np.ndarray  # 3x3 about the CoM, link axes
    geoms: tuple[Geom, ...] = ()


_ALONG_X = (0.0, np.pi / 2, 0.0)


def _mirror(geoms: tuple[Geom, ...]) -> tuple[Geom, ...]:
    return tuple(Geom(g.kind, g.size, (g.pos[0], -g.pos[1], g.pos[2]), g.rpy) for g in geoms)


_LEFT_GEOMS: dict[str, tuple[Geom, ...]] = {
    "LBicep": (Geom("capsule", (0.025, 0.07), (0.05, 0.0, 0.0), _ALONG_X),),
    "LForeArm": (Geom("capsule", (0.022, 0.035), (0.03, 0.0, 0.0), _ALONG_X),),
    "l_wrist": (Geom("capsule", (0.022, 0.05), (0.035, 0.0, 0.0), _ALONG_X),),
    "LThigh": (Geom("box", (0.07, 0.07, 0.09), (0.0, 0.0, -0.05)),),
    "LTibia": (Geom("box", (0.07, 0.07, 0.09), (0.0, 0.0, -0.0514)),),
    "l_ankle": (Geom("box", (0.16, 0.08, 0.03), (0.02, 0.003, -FOOT_HEIGHT + 0.015)),),
}
_RIGHT_NAMES = {
    "LBicep": "RBicep",
    "LForeArm": "RForeArm",
    "l_wrist": "r_wrist",
    "LThigh": "RThigh",
    "LTibia": "RTibia",
    "l_ankle": "r_ankle",
}
GEOMS: dict[str, tuple[Geom, ...]] = {
    "torso": (Geom("box", (0.10, 0.12, 0.19), (0.0, 0.0, 0.02)),),
    "Head": (Geom("sphere", (0.062,), (0.0, 0.0, 0.055)),),
    **_LEFT_GEOMS,
    **{_RIGHT_NAMES[k]: _mirror(v) for k, v in _LEFT_GEOMS.items()},
}


def _inertia(d: dict[str, float]) -> np.ndarray:
    return np.array(
        [
            [d["ixx"], d["ixy"], d["ixz"]],
            [d["ixy"], d["iyy"], d["iyz"]],
            [d["ixz"], d["iyz"], d["izz"]],
        ]
    )


@dataclass(frozen=True)
class Body:
    links: dict[str, Link]
    joints: tuple[Joint, ...]

    @property
    def total_mass(self) -> float:
        return sum(link.mass for link in self.links.values())


def nao_body() -> Body:
    facts = nao_facts()["links"]
    links = {
        name: Link(
            name=name,
            mass=f["mass_kg"],
            com=tuple(f["com_m_link_frame"]),
            inertia=_inertia(f["inertia_about_com_kg_m2"]),
            geoms=GEOMS.get(name, ()),
        )
        for name, f in facts.items()
    }
    return Body(links, JOINTS)


@dataclass(frozen=True)
class Ball:
    """RoboCup SPL ball (B-Human Ball2016SPL: radius 5 cm, 45 g)."""

    radius: float = 0.05
    mass: float = 0.045

    @property
    def inertia(self) -> float:
        return 0.4 * self.mass * self.radius**2


@dataclass(frozen=True)
class Contacts:
    """Friction actually in effect at each kind of contact, engine-independent.

    The engines combine two surfaces differently (PyBullet multiplies, MuJoCo takes the
    larger, or a priority geom's, or an explicit pair's value); each generator and engine
    adapter sets its own parameters so that these are the effective values.
    Foot-carpet friction is not published (estimated); ball values follow B-Human's
    sliding friction, with a rolling resistance (m) small enough that a good kick rolls
    a few metres, as in the paper.
    """

    robot_ground: float = 1.0
    ball_ground: float = 0.4
    ball_rolling: float = 0.002

    @property
    def ball_robot(self) -> float:
        """Ball against any robot part: the product of the two surfaces' values."""
        return self.ball_ground * self.robot_ground

    @property
    def ball_robot_rolling(self) -> float:
        return self.ball_rolling * self.robot_ground

    def scaled(self, factor: float) -> Contacts:
        """All sliding friction times ``factor`` (a scenario's friction mismatch)."""
        return Contacts(self.robot_ground * factor, self.ball_ground * factor, self.ball_rolling)


@dataclass(frozen=True)
class StartPose:
    """Where everything starts: the torso frame in the world and the ball centre."""

    torso: Frame
    joints: np.ndarray
    ball: np.ndarray

    @property
    def torso_quat_wxyz(self) -> np.ndarray:
        return rotation_to_quat_wxyz(self.torso.rotation)


#: Gap between the right toe and the ball at the start.
BALL_GAP = 0.01


@dataclass(frozen=True)
class World:
    body: Body = field(default_factory=nao_body)
    ball: Ball = field(default_factory=Ball)
    contacts: Contacts = field(default_factory=Contacts)

    def start_pose(self, q: np.ndarray = STAND_INIT) -> StartPose:
        """Soles flat on the ground (z = 0), feet centred on the origin, the ball
        ``BALL_GAP`` ahead of the right toe."""
        rel = link_frames(q)
        rot = rel["l_ankle"].rotation.T  # turn the torso so that the foot frame is level
        level = link_frames(q, Frame(rot, np.zeros(3)))
        ankles = [level[n].position for n in FOOT_LINKS]
        mid = (ankles[0] + ankles[1]) / 2
        pos = np.array([-mid[0], -mid[1], FOOT_HEIGHT - min(a[2] for a in ankles)])
        sole = self.body.links["r_ankle"].geoms[0]
        right = ankles[1] + pos
        toe = right[0] + sole.pos[0] + sole.size[0] / 2
        ball = np.array([toe + BALL_GAP + self.ball.radius, right[1], self.ball.radius])
        return StartPose(Frame(rot, pos), np.asarray(q, dtype=float), ball)
