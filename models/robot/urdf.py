"""URDF for PyBullet (and any URDF tool): the NAO, the ball, the ground, one file each.

URDF holds one articulated body per file, so the world comes in three parts.
PyBullet multiplies the two surfaces' friction: the ground carries 1.0 (and no
rolling or spinning friction), so the value on the robot or the ball is the
value in effect (see :class:`models.robot.body.Contacts`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from models.robot.body import Ball, Body, Contacts, Geom, Link, World
from models.robot.xmlgen import fmt, to_text

GROUND_SIZE = (40.0, 40.0, 0.1)


def _origin(parent: ET.Element, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=fmt(xyz), rpy=fmt(rpy))


def _geometry(parent: ET.Element, g: Geom) -> None:
    geo = ET.SubElement(parent, "geometry")
    if g.kind == "box":
        ET.SubElement(geo, "box", size=fmt(g.size))
    elif g.kind == "sphere":
        ET.SubElement(geo, "sphere", radius=fmt(g.size[0]))
    elif g.kind == "capsule":
        ET.SubElement(geo, "capsule", radius=fmt(g.size[0]), length=fmt(g.size[1]))
    else:
        raise ValueError(f"unknown geom kind {g.kind!r}")


def _inertial(parent: ET.Element, mass: float, com, inertia) -> None:
    inertial = ET.SubElement(parent, "inertial")
    _origin(inertial, com)
    ET.SubElement(inertial, "mass", value=fmt(mass))
    ET.SubElement(
        inertial,
        "inertia",
        ixx=fmt(inertia[0][0]),
        ixy=fmt(inertia[0][1]),
        ixz=fmt(inertia[0][2]),
        iyy=fmt(inertia[1][1]),
        iyz=fmt(inertia[1][2]),
        izz=fmt(inertia[2][2]),
    )


def _contact(parent: ET.Element, lateral: float, rolling: float = 0.0) -> None:
    contact = ET.SubElement(parent, "contact")
    ET.SubElement(contact, "lateral_friction", value=fmt(lateral))
    ET.SubElement(contact, "rolling_friction", value=fmt(rolling))
    ET.SubElement(contact, "spinning_friction", value=fmt(0.0))


def _link(robot: ET.Element, link: Link, contacts: Contacts) -> None:
    el = ET.SubElement(robot, "link", name=link.name)
    _inertial(el, link.mass, link.com, link.inertia)
    for g in link.geoms:
        col = ET.SubElement(el, "collision")
        _origin(col, g.pos, g.rpy)
        _geometry(col, g)
    _contact(el, contacts.robot_ground)


def robot_urdf(body: Body, contacts: Contacts) -> str:
    robot = ET.Element("robot", name="nao")
    for link in body.links.values():
        _link(robot, link, contacts)
    for j in body.joints:
        el = ET.SubElement(robot, "joint", name=j.name, type="revolute")
        ET.SubElement(el, "parent", link=j.parent)
        ET.SubElement(el, "child", link=j.child)
        _origin(el, j.origin)
        ET.SubElement(el, "axis", xyz=fmt(j.axis))
        ET.SubElement(
            el,
            "limit",
            lower=fmt(j.lower),
            upper=fmt(j.upper),
            effort=fmt(j.max_effort),
            velocity=fmt(j.max_velocity),
        )
    return to_text(robot)


def ball_urdf(ball: Ball, contacts: Contacts) -> str:
    robot = ET.Element("robot", name="ball")
    link = ET.SubElement(robot, "link", name="ball")
    i = ball.inertia
    _inertial(link, ball.mass, (0, 0, 0), ((i, 0, 0), (0, i, 0), (0, 0, i)))
    col = ET.SubElement(link, "collision")
    _origin(col, (0, 0, 0))
    _geometry(col, Geom("sphere", (ball.radius,)))
    _contact(link, contacts.ball_ground, contacts.ball_rolling)
    return to_text(robot)


def ground_urdf() -> str:
    robot = ET.Element("robot", name="ground")
    link = ET.SubElement(robot, "link", name="ground")
    _inertial(link, 0.0, (0, 0, 0), ((0, 0, 0), (0, 0, 0), (0, 0, 0)))
    col = ET.SubElement(link, "collision")
    _origin(col, (0, 0, -GROUND_SIZE[2] / 2))
    _geometry(col, Geom("box", GROUND_SIZE))
    _contact(link, 1.0)
    return to_text(robot)


def world_urdfs(world: World) -> dict[str, str]:
    """The three URDF files of the world, by part name."""
    return {
        "robot": robot_urdf(world.body, world.contacts),
        "ball": ball_urdf(world.ball, world.contacts),
        "ground": ground_urdf(),
    }
