"""The one keyframe timeline every simulator, the mock robot and the bridge play.

The robot starts at StandInit, reaches keyframe 1 after ``d1``, 2 after
``d2``, 3, 4, then cycles 4 -> 1 (again taking ``d1``) -> 2 ... Between two
knots the joints follow a cubic with zero velocity at both ends
(``a + (b - a)(3s^2 - 2s^3)``), so the peak speed of a segment is
``1.5 |b - a| / d``. ``speed`` < 1 stretches time: 0.25 plays 4x slower.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.errors import InputError
from models.motion.keyframes import N_KEYFRAMES, Motion
from models.robot.joints import STAND_INIT

#: Peak of d/ds (3s^2 - 2s^3) on [0, 1].
PEAK_SPEED_FACTOR = 1.5


@dataclass(frozen=True)
class Knot:
    time: float
    pose: np.ndarray


class Timeline:
    def __init__(self, motion: Motion, speed: float = 1.0, start: np.ndarray = STAND_INIT) -> None:
        if not 0.0 < speed <= 1.0:
            raise InputError(f"speed must be in (0, 1], got {speed}")
        self.motion = motion
        self.speed = speed
        self.start = np.asarray(start, dtype=float)
        self.durations = motion.durations / speed
        self.period = float(self.durations.sum())
        # From keyframe 1 on, the cycle is 1->2 (d2), 2->3 (d3), 3->4 (d4), 4->1 (d1).
        self._seg_durations = np.roll(self.durations, -1)
        self._seg_ends = np.cumsum(self._seg_durations)
        self._seg_starts = self._seg_ends - self._seg_durations
        kf = motion.keyframes
        self._seg_from, self._seg_to = kf, np.roll(kf, -1, axis=0)

    def knots(self, until: float) -> list[Knot]:
        """Start pose at t=0, then every keyframe reached up to and including the first at or
        after ``until`` seconds."""
        out = [Knot(0.0, self.start)]
        t, k = 0.0, 0
        while t < until:
            t += float(self.durations[k])
            out.append(Knot(t, self.motion.keyframes[k]))
            k = (k + 1) % N_KEYFRAMES
        return out

    def sample(self, times: np.ndarray) -> np.ndarray:
        """Joint angles (len(times), 24) at the given times (s, >= 0), vectorised."""
        times = np.asarray(times, dtype=float)
        first = float(self.durations[0])
        kf = self.motion.keyframes
        out = np.empty((times.size, kf.shape[1]))
        head = times < first
        if head.any():
            s = times[head] / first
            out[head] = _blend(self.start, kf[0], s)
        rest = ~head
        if rest.any():
            phase = np.mod(times[rest] - first, self.period)
            seg = np.searchsorted(self._seg_ends, phase, side="right")
            np.minimum(seg, N_KEYFRAMES - 1, out=seg)
            s = (phase - self._seg_starts[seg]) / self._seg_durations[seg]
            out[rest] = _blend(self._seg_from[seg], self._seg_to[seg], s)
        return out

    def peak_velocity(self) -> np.ndarray:
        """Each joint's highest speed (rad/s) anywhere on the timeline."""
        poses = [self.start, *self.motion.keyframes]
        steps = [np.abs(poses[i + 1] - poses[i]) / self.durations[i] for i in range(N_KEYFRAMES)]
        steps.append(
            np.abs(self.motion.keyframes[0] - self.motion.keyframes[-1]) / self.durations[0]
        )
        return PEAK_SPEED_FACTOR * np.max(steps, axis=0)


def _ease(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _blend(a: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Rows from ``a`` to ``b`` (each (24,) or (n, 24)) at phases ``s`` (n,)."""
    return a + (b - a) * _ease(s)[:, None]
