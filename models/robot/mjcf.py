"""MJCF for MuJoCo: the NAO, the ball and the ground in one file.

Angles are radians (``<compiler angle="radian"/>``). Friction is set so that
each contact has the value of :class:`models.robot.body.Contacts` in effect: the
ground has priority over the robot (its friction wins), and every ball
contact is an explicit pair (the first with the ground, then one per robot
geom) carrying the product rule PyBullet applies.
The robot does not collide with itself (as in PyBullet without
``URDF_USE_SELF_COLLISION``). A keyframe ``start`` holds the start pose.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from models.robot.actuators import servo_model
from models.robot.body import FOOT_LINKS, Body, Contacts, Geom, Link, StartPose, World
from models.robot.joints import JOINT_NAMES
from models.robot.kinematics import rotation_to_quat_wxyz, rpy_to_rotation
from models.robot.xmlgen import fmt, to_text
from models.task.settings import SimSettings, default_settings
from models.vocab import Engine

#: Contact softness (time constant, damping ratio) and impedance of every contact.
SOLREF = (0.005, 1.0)
SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


#: Contact sensors (name -> the subtree they count against the ground), in this order.
GROUND_CONTACT_SENSORS = {
    "ground/robot": "torso",
    "ground/l_foot": FOOT_LINKS[0],
    "ground/r_foot": FOOT_LINKS[1],
}


def ground_friction(c: Contacts) -> tuple[float, float, float]:
    return (c.robot_ground, 0.0, 0.0)


def ball_ground_friction(c: Contacts) -> tuple[float, ...]:
    """Pair friction (slide, slide, spin, roll, roll); spinning is negligible, as in PyBullet."""
    return (c.ball_ground, c.ball_ground, 1e-5, c.ball_rolling, c.ball_rolling)


def ball_robot_friction(c: Contacts) -> tuple[float, ...]:
    return (c.ball_robot, c.ball_robot, 1e-5, c.ball_robot_rolling, c.ball_robot_rolling)


#: A sprung floor's constant impedance (MuJoCo's d): with it, the standing robot rests at
#: a penetration of ``(1 - d) / d * g * d^2 * timeconst^2`` (damping ratio 1).
FLOOR_IMPEDANCE = 0.9


def floor_contact(
    stiffness: float, damping: float, robot_mass: float, gravity: float = 9.81
) -> tuple[tuple[float, float], tuple[float, ...]]:
    """MuJoCo's solref and solimp for a floor of ``stiffness`` (N/m over the robot's
    weight) and ``damping`` (N s/m): the time constant that sinks the standing robot as
    far as that spring would, the damping ratio of that spring on the robot's mass. 0 is
    MuJoCo's own stiff contact. (MuJoCo keeps a time constant above two time steps, so the
    stiffest sprung floors are as stiff as it goes.)"""
    if stiffness <= 0:
        return SOLREF, SOLIMP
    d = FLOOR_IMPEDANCE
    sink = robot_mass * gravity / stiffness
    timeconst = (sink / ((1 - d) / d * gravity * d * d)) ** 0.5
    ratio = damping / (2 * (stiffness * robot_mass) ** 0.5) if damping > 0 else 1.0
    return (timeconst, ratio), (d, d, 0.001, 0.5, 2.0)


def geom_name(link: str, index: int) -> str:
    return f"{link}/{index}"


def _geom(parent: ET.Element, name: str, g: Geom) -> None:
    attrs = {"name": name, "pos": fmt(g.pos)}
    if g.kind == "box":
        attrs |= {"type": "box", "size": fmt(np.asarray(g.size) / 2)}
    elif g.kind == "sphere":
        attrs |= {"type": "sphere", "size": fmt(g.size[0])}
    elif g.kind == "capsule":
        attrs |= {"type": "capsule", "size": fmt((g.size[0], g.size[1] / 2))}
    else:
        raise ValueError(f"unknown geom kind {g.kind!r}")
    if any(g.rpy):
        attrs["quat"] = fmt(rotation_to_quat_wxyz(rpy_to_rotation(g.rpy)))
    ET.SubElement(parent, "geom", attrs, **{"class": "robot"})


def _inertial(parent: ET.Element, link: Link) -> None:
    i = link.inertia
    ET.SubElement(
        parent,
        "inertial",
        pos=fmt(link.com),
        mass=fmt(link.mass),
        fullinertia=fmt((i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])),
    )


def _looks(root: ET.Element) -> None:
    """Textures and colours for pictures; they do not touch the physics."""
    assets = ET.SubElement(root, "asset")
    ET.SubElement(
        assets,
        "texture",
        name="carpet",
        type="2d",
        builtin="checker",
        width="256",
        height="256",
        rgb1="0.25 0.5 0.25",
        rgb2="0.3 0.55 0.3",
    )
    ET.SubElement(assets, "material", name="carpet", texture="carpet", texrepeat="20 20")


def _defaults(root: ET.Element, settings: SimSettings) -> None:
    default = ET.SubElement(root, "default")
    # Damping is in the servo's torque (the same explicit law in every engine).
    ET.SubElement(default, "joint", damping="0", armature="0")
    ET.SubElement(default, "geom", solref=fmt(SOLREF), solimp=fmt(SOLIMP))
    robot = ET.SubElement(default, "default", {"class": "robot"})
    ET.SubElement(
        robot, "geom", contype="1", conaffinity="0", condim="3", group="1", rgba="0.85 0.85 0.88 1"
    )


def mjcf(world: World, start: StartPose, settings: SimSettings | None = None) -> str:
    settings = settings or default_settings(Engine.MUJOCO)
    body: Body = world.body
    contacts: Contacts = world.contacts
    root = ET.Element("mujoco", model="nao")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(
        root,
        "option",
        timestep=fmt(settings.timestep),
        iterations=str(settings.solver_iterations),
        integrator={
            "implicitfast": "implicitfast",
            "euler": "Euler",
            "implicit": "implicit",
            "rk4": "RK4",
        }[settings.integrator],
        solver={"newton": "Newton", "cg": "CG", "pgs": "PGS"}[settings.solver],
        cone="elliptic" if settings.friction_cone == "elliptic" else "pyramidal",
    )
    _defaults(root, settings)
    _looks(root)
    wb = ET.SubElement(root, "worldbody")
    ET.SubElement(wb, "light", name="sun", pos="0 0 3", dir="0 0 -1", directional="true")
    ET.SubElement(
        wb,
        "geom",
        name="ground",
        type="plane",
        size="20 20 0.1",
        priority="1",
        condim="3",
        friction=fmt(ground_friction(contacts)),
        contype="0",
        conaffinity="1",
        material="carpet",
    )
    elements: dict[str, ET.Element] = {}
    torso = ET.SubElement(
        wb, "body", name="torso", pos=fmt(start.torso.position), quat=fmt(start.torso_quat_wxyz)
    )
    ET.SubElement(torso, "freejoint", name="root")
    elements["torso"] = torso
    armature = dict(zip(JOINT_NAMES, servo_model(settings.servo).armature, strict=True))
    for j in body.joints:  # parents come first in the joint table
        child = ET.SubElement(elements[j.parent], "body", name=j.child, pos=fmt(j.origin))
        ET.SubElement(
            child,
            "joint",
            name=j.name,
            axis=fmt(j.axis),
            range=fmt((j.lower, j.upper)),
            armature=fmt(armature.get(j.name, 0.0)),
        )
        elements[j.child] = child
    robot_geoms = []
    for name, link in body.links.items():
        _inertial_first(elements[name], link)
        for k, g in enumerate(link.geoms):
            _geom(elements[name], geom_name(name, k), g)
            robot_geoms.append(geom_name(name, k))
    ball = ET.SubElement(wb, "body", name="ball", pos=fmt(start.ball))
    ET.SubElement(ball, "freejoint", name="ball")
    i = world.ball.inertia
    ET.SubElement(
        ball, "inertial", pos="0 0 0", mass=fmt(world.ball.mass), diaginertia=fmt((i, i, i))
    )
    ET.SubElement(
        ball,
        "geom",
        name="ball",
        type="sphere",
        size=fmt(world.ball.radius),
        contype="0",
        conaffinity="0",
        rgba="0.95 0.95 0.95 1",
    )
    pairs = ET.SubElement(root, "contact")
    # Pairs default to solref 0.02, not the geoms' softness: give them the same explicitly.
    soft = {"condim": "6", "solref": fmt(SOLREF), "solimp": fmt(SOLIMP)}
    ball_ground = fmt(ball_ground_friction(contacts))
    ET.SubElement(
        pairs, "pair", {"geom1": "ball", "geom2": "ground", "friction": ball_ground, **soft}
    )
    ball_robot = fmt(ball_robot_friction(contacts))
    for name in robot_geoms:
        ET.SubElement(
            pairs, "pair", {"geom1": "ball", "geom2": name, "friction": ball_robot, **soft}
        )
    act = ET.SubElement(root, "actuator")
    for j in body.joints:
        # The control is the servo law's torque, limited by the law itself (the friction
        # added after its clip must not be clamped again).
        ET.SubElement(act, "motor", name=j.name, joint=j.name, gear="1", ctrllimited="false")
    # How many robot-ground contacts there are, and how many of them are each foot's: the
    # fall rule's contact half without a Python loop over the contacts every tick.
    sensors = ET.SubElement(root, "sensor")
    for name, subtree in GROUND_CONTACT_SENSORS.items():
        ET.SubElement(sensors, "contact", name=name, subtree1=subtree, geom2="ground", data="found")
    keyframe = ET.SubElement(root, "keyframe")
    qpos = np.concatenate(
        [
            start.torso.position,
            start.torso_quat_wxyz,
            start.joints,
            start.ball,
            [1.0, 0.0, 0.0, 0.0],
        ]
    )
    ET.SubElement(
        keyframe, "key", name="start", qpos=fmt(qpos), ctrl=fmt(np.zeros(len(body.joints)))
    )
    return to_text(root)


def _inertial_first(el: ET.Element, link: Link) -> None:
    """MJCF wants a body's inertial before its child bodies; insert it at the top."""
    holder = ET.Element("holder")
    _inertial(holder, link)
    el.insert(
        1 if el.find("joint") is not None or el.find("freejoint") is not None else 0, holder[0]
    )
