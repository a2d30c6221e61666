"""Forward kinematics of the NAO joint tree (numpy), for start poses and checks.

Every joint frame has the torso's orientation at the zero pose (all origin
rpy are zero), so a link frame is its parent's, moved by the joint origin and
turned about the joint axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.robot.joints import JOINT_NAMES, JOINTS, couple


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis (Rodrigues)."""
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    c, s = np.cos(angle), np.sin(angle)
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + s * k + (1 - c) * (k @ k)


@dataclass(frozen=True)
class Frame:
    rotation: np.ndarray
    position: np.ndarray

    def apply(self, point: np.ndarray | tuple[float, float, float]) -> np.ndarray:
        return self.rotation @ np.asarray(point, dtype=float) + self.position


def link_frames(q: np.ndarray, root: Frame | None = None) -> dict[str, Frame]:
    """World frames of all 25 modelled links for joint angles ``q`` (24, genome order)."""
    q = couple(q)
    frames = {"torso": root or Frame(np.eye(3), np.zeros(3))}
    angle = dict(zip(JOINT_NAMES, q, strict=True))
    for j in JOINTS:  # the table lists every parent before its children
        parent = frames[j.parent]
        rot = parent.rotation @ axis_angle(np.array(j.axis), angle[j.name])
        frames[j.child] = Frame(rot, parent.apply(j.origin))
    return frames


def rotation_to_quat_wxyz(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    w = np.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    quat = np.array([w, x, y, z])
    return quat / np.linalg.norm(quat)


def rpy_to_rotation(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF convention: roll about X, then pitch about Y, then yaw about Z (fixed axes)."""
    r, p, y = rpy
    return (
        axis_angle(np.array([0, 0, 1.0]), y)
        @ axis_angle(np.array([0, 1.0, 0]), p)
        @ axis_angle(np.array([1.0, 0, 0]), r)
    )
