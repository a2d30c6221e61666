"""The bridge's safety rules as pure functions, so each can be tested on its own.

Nothing reaches the robot unless it passed these: the speed factor within the bridge's
maximum, every joint's peak speed on the slowed timeline within the allowed fraction of
the NAO's limit, and every commanded angle clamped into the joint limits (the knots
actually sent are the clamped ones, and they are what the outcome records).
"""

from __future__ import annotations

import math

import numpy as np

from models.motion.speed import Playback
from models.motion.timeline import Timeline
from models.robot.joints import JOINT_NAMES, LOWER, MAX_VELOCITY, UPPER, couple


class Refusal(Exception):
    """A request the bridge will not execute; ``code`` is one of
    :data:`models.wire.robot_protocol.REFUSAL_CODES`."""

    def __init__(self, code: str, reason: str) -> None:
        super().__init__(reason)
        self.code = code
        self.reason = reason


def clamp(q: np.ndarray) -> np.ndarray:
    """Angles (..., 24) inside the joint limits, RHipYawPitch following LHipYawPitch."""
    return couple(np.clip(q, LOWER, UPPER))


def check_speed(speed: float, max_speed: float) -> None:
    if not 0.0 < speed <= max_speed:
        raise Refusal("speed", f"speed {speed:g} is above this bridge's maximum of {max_speed:g}")


def check_playback(playback: Playback, max_episode_s: float) -> None:
    """Refuse a ticket whose motion time is above what this bridge plays."""
    if playback.motion_s > max_episode_s + 1e-9:
        raise Refusal(
            "ticket",
            f"the ticket plays {playback.motion_s:g} s of motion time, above this bridge's "
            f"--max-episode of {max_episode_s:g} s",
        )


def check_velocity(timeline: Timeline, fraction: float) -> None:
    """Refuse if any joint would move faster than ``fraction`` of its NAO limit."""
    peak = timeline.peak_velocity()
    allowed = fraction * MAX_VELOCITY
    worst = int(np.argmax(peak / allowed))
    if peak[worst] > allowed[worst] * (1 + 1e-9):
        raise Refusal(
            "velocity",
            f"{JOINT_NAMES[worst]} would reach {peak[worst]:.2f} rad/s at speed "
            f"{timeline.speed:g}, above the allowed {allowed[worst]:.2f} rad/s "
            f"({fraction:g} of the NAO's limit): play it slower",
        )


def tilt_deg(angle_x: float, angle_y: float) -> float:
    """Torso tilt from vertical from the IMU's AngleX (roll) and AngleY (pitch)."""
    return math.degrees(math.acos(max(-1.0, min(1.0, math.cos(angle_x) * math.cos(angle_y)))))
