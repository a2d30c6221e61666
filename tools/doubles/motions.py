"""Motions the robot doubles' users play: known, quick, and safe on the mock robot."""

from __future__ import annotations

import numpy as np

from models.motion.keyframes import Motion
from models.robot.joints import JOINT_NAMES, STAND_INIT


def arm_swing() -> Motion:
    """Both arms swing back and forth, twice in a second of motion time, while the legs
    stand: a motion that moves fast (about 2 rad/s at speed 0.5) and cannot fall."""
    a, b = STAND_INIT.copy(), STAND_INIT.copy()
    left, right = JOINT_NAMES.index("LShoulderPitch"), JOINT_NAMES.index("RShoulderPitch")
    a[left], a[right] = 1.0, 1.8
    b[left], b[right] = 1.8, 1.0
    return Motion(np.array([a, b, a, b]), np.full(4, 0.25))
