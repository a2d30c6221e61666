"""The robot's current pose as a stick figure in braille dots, seen from the front and
from its right side.

The pose is the kernel's forward kinematics (:func:`models.robot.kinematics.link_frames`)
of the measured joint angles, turned by the torso's IMU angles and set down so its
lowest point touches the floor: a robot that leans, kicks or lies on the floor looks it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from models.robot.kinematics import Frame, axis_angle, link_frames

#: Extra points on the links, in the link's frame (m, from the NAO's link lengths).
_TIPS = {
    "head_top": ("Head", (0.0, 0.0, 0.10)),
    "nose": ("Head", (0.06, 0.0, 0.05)),
    "l_hand": ("l_wrist", (0.05775, 0.0, 0.01231)),
    "r_hand": ("r_wrist", (0.05775, 0.0, 0.01231)),
    "l_toe": ("l_ankle", (0.10, 0.0, -0.04519)),
    "l_heel": ("l_ankle", (-0.05, 0.0, -0.04519)),
    "r_toe": ("r_ankle", (0.10, 0.0, -0.04519)),
    "r_heel": ("r_ankle", (-0.05, 0.0, -0.04519)),
    "pelvis": ("torso", (0.0, 0.0, -0.085)),
}
SEGMENTS = (
    ("pelvis", "Neck"),
    ("Neck", "head_top"),
    ("head_top", "nose"),
    ("LShoulder", "RShoulder"),
    ("LPelvis", "RPelvis"),
    ("LShoulder", "LElbow"),
    ("LElbow", "l_wrist"),
    ("l_wrist", "l_hand"),
    ("RShoulder", "RElbow"),
    ("RElbow", "r_wrist"),
    ("r_wrist", "r_hand"),
    ("LPelvis", "LTibia"),
    ("LTibia", "l_ankle"),
    ("l_ankle", "l_toe"),
    ("l_ankle", "l_heel"),
    ("l_heel", "l_toe"),
    ("RPelvis", "RTibia"),
    ("RTibia", "r_ankle"),
    ("r_ankle", "r_toe"),
    ("r_ankle", "r_heel"),
    ("r_heel", "r_toe"),
)
#: World span shown (m): a standing NAO is 0.58 m tall and lies about as long, so a
#: fallen one only just fits across.
SPAN_X, SPAN_Z = 0.6, 0.64
#: Screen x axis per view: the front view looks at the robot's face (its left on the
#: right), the side view at its right side (it faces right).
VIEWS = {"front": np.array([0.0, 1.0, 0.0]), "side": np.array([1.0, 0.0, 0.0])}
_BITS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))  # [row][col] in a cell


def pose_points(joints: Sequence[float], imu: Sequence[float] = ()) -> dict[str, np.ndarray]:
    """World points of the skeleton, torso turned by the IMU's (AngleX, AngleY), feet or
    whatever is lowest on the floor (z = 0)."""
    roll, pitch = (imu[0], imu[1]) if len(imu) == 2 else (0.0, 0.0)
    turn = axis_angle(np.array([0.0, 1.0, 0.0]), pitch) @ axis_angle(np.array([1.0, 0, 0]), roll)
    frames = link_frames(np.asarray(joints, dtype=float), Frame(turn, np.zeros(3)))
    points = {name: f.position for name, f in frames.items()}
    for name, (link, offset) in _TIPS.items():
        points[name] = frames[link].apply(np.array(offset))
    floor = min(p[2] for p in points.values())
    return {name: p - np.array([0.0, 0.0, floor]) for name, p in points.items()}


def draw(points: dict[str, np.ndarray], view: str, width: int, height: int) -> list[str]:
    """At most ``height`` lines of ``width`` braille cells: the skeleton, centred, on the
    floor (the last line). The scale is fixed by the space, not by the pose."""
    axis = VIEWS[view]
    scale = min(2 * width / SPAN_X, (4 * height - 1) / SPAN_Z)
    canvas = Braille(width, min(height, math.ceil((SPAN_Z * scale + 1) / 4)))
    across = [p @ axis for p in points.values()]
    centre = (min(across) + max(across)) / 2

    def dot(p: np.ndarray) -> tuple[float, float]:
        return canvas.w / 2 + (p @ axis - centre) * scale, canvas.h - 1 - p[2] * scale

    for x in range(0, canvas.w, 2):
        canvas.set(x, canvas.h - 1)
    for a, b in SEGMENTS:
        canvas.line(*dot(points[a]), *dot(points[b]))
    return canvas.rows()


class Braille:
    """A dot canvas of ``width`` x ``height`` cells, 2 x 4 dots each."""

    def __init__(self, width: int, height: int) -> None:
        self.cells_w, self.cells_h = max(1, width), max(1, height)
        self.w, self.h = 2 * self.cells_w, 4 * self.cells_h
        self._cells = np.zeros((self.cells_h, self.cells_w), dtype=np.int32)

    def set(self, x: float, y: float) -> None:
        xi, yi = round(x), round(y)
        if 0 <= xi < self.w and 0 <= yi < self.h:
            self._cells[yi // 4, xi // 2] |= _BITS[yi % 4][xi % 2]

    def line(self, x0: float, y0: float, x1: float, y1: float) -> None:
        steps = max(1, round(max(abs(x1 - x0), abs(y1 - y0))))
        for i in range(steps + 1):
            t = i / steps
            self.set(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t)

    def rows(self) -> list[str]:
        return ["".join(chr(0x2800 + int(c)) if c else " " for c in row) for row in self._cells]
