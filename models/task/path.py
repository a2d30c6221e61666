"""The path of an episode, sampled sparsely: where the robot's centre of mass went, how
far its torso tilted and how close its centre of mass came to leaving the support of
its feet. Each episode carries one, so the gate can ask how closely two engines agree on
a motion's course and how near the edge a trial passed, not only how it ended.

A sample is ``(tilt_deg, com_x, com_y, margin)``: the torso's tilt from vertical, the
whole-body centre of mass on the floor (m, world frame), and the support margin (m):
the signed distance from that point to the edge of the convex hull of the feet's floor
contacts, positive inside, negative outside (and ``-`` :data:`NO_SUPPORT` with no foot on
the floor). A foot rocking on an edge touches along a line, a hull with no inside, so
the margin is then at most 0 even with the centre of mass above that edge: a low margin
says the robot stood on little, not only that it leaned out. The samples are evenly
spaced over the playback (:data:`SAMPLES` of them at its end); an episode that ends in a
fall stops early.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from models.checks import number
from models.errors import InputError

#: Samples over a whole playback: one per 0.2 s of a 5 s motion at any speed. Together
#: they cost 1-1.5 % of a PyBullet episode and 1.5-5 % of a MuJoCo one (measured with and
#: without, side by side), little enough for every episode to carry its path.
SAMPLES = 25
#: The margin's floor (m): no foot touching, or a centre of mass this far out.
NO_SUPPORT = 1.0
#: Decimals kept per value (0.1 mm, 0.0001 deg): far below what differs between engines.
DECIMALS = 4

Sample = tuple[float, float, float, float]


def sample_ticks(total_ticks: int) -> list[int]:
    """The control ticks (1-based) after which to sample a playback of ``total_ticks``."""
    n = min(SAMPLES, total_ticks)
    return sorted({round(total_ticks * (k + 1) / n) for k in range(n)}) if n else []


Point = tuple[float, float]


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull(points: list[Point]) -> list[Point]:
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain), in plain
    floats: it runs at every path sample, on a dozen points, where numpy's call overhead
    would dominate."""
    pts = sorted(set(points))
    if len(pts) < 3:
        return pts

    def chain(seq: list[Point]) -> list[Point]:
        out: list[Point] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return chain(pts) + chain(pts[::-1])


def _segment_distance(p: Point, a: Point, b: Point) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    length = ax * ax + ay * ay
    t = (
        0.0
        if length == 0
        else min(1.0, max(0.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / length))
    )
    return math.hypot(p[0] - a[0] - t * ax, p[1] - a[1] - t * ay)


def support_margin(point: Sequence[float] | np.ndarray, contacts: np.ndarray) -> float:
    """Signed distance (m) from ``point`` (x, y) to the edge of the convex hull of the
    contact points (n, 2 or 3; only x and y count): positive inside, negative outside; a
    hull of one or two points has no inside. Clipped to :data:`NO_SUPPORT`."""
    p = (float(point[0]), float(point[1]))
    rows = np.asarray(contacts, dtype=float)
    if rows.size == 0:
        return -NO_SUPPORT
    hull = _hull([(x, y) for x, y in rows.reshape(len(rows), -1)[:, :2].tolist()])
    if len(hull) == 1:
        return max(-math.dist(p, hull[0]), -NO_SUPPORT)
    edges = list(zip(hull, hull[1:] + hull[:1], strict=True))
    distance = min(_segment_distance(p, a, b) for a, b in edges)
    inside = len(hull) >= 3 and all(_cross(a, b, p) >= 0 for a, b in edges)
    return max(-NO_SUPPORT, min(NO_SUPPORT, distance if inside else -distance))


def sample(tilt_deg: float, com: Sequence[float] | np.ndarray, margin: float) -> Sample:
    return (
        round(float(tilt_deg), DECIMALS),
        round(float(com[0]), DECIMALS),
        round(float(com[1]), DECIMALS),
        round(float(margin), DECIMALS),
    )


def checked(value: object) -> tuple[Sample, ...]:
    """A path as it arrives from another process: at most a few hundred 4-number rows.
    Checked all at once (a store holds thousands); a faulty one is then named by row."""
    if not isinstance(value, list | tuple) or len(value) > 10 * SAMPLES:
        raise InputError(f"episode path: must be a list of at most {10 * SAMPLES} samples")
    rows = _within_bounds(value)
    return rows if rows is not None else _checked_by_row(value)


_LOW = np.array([0.0, -1e3, -1e3, -NO_SUPPORT])
_HIGH = np.array([180.0, 1e3, 1e3, NO_SUPPORT])


def _within_bounds(value: list[Any] | tuple[Any, ...]) -> tuple[Sample, ...] | None:
    shaped = all(
        isinstance(row, list | tuple)
        and len(row) == 4
        and all(type(v) in (int, float) for v in row)
        for row in value
    )
    if not shaped:
        return None
    try:
        a = np.array(value, dtype=float).reshape(-1, 4)
    except OverflowError:
        return None
    if not (np.isfinite(a).all() and (a >= _LOW).all() and (a <= _HIGH).all()):
        return None
    return tuple((r[0], r[1], r[2], r[3]) for r in a.tolist())


def _checked_by_row(value: list[Any] | tuple[Any, ...]) -> tuple[Sample, ...]:
    out = []
    for k, row in enumerate(value):
        if not isinstance(row, list | tuple) or len(row) != 4:
            raise InputError(f"episode path[{k}]: must be [tilt_deg, com_x, com_y, margin]")
        tilt = number(f"episode path[{k}] tilt_deg", row[0], 0.0, 180.0)
        x, y = (number(f"episode path[{k}] com", v, -1e3, 1e3) for v in row[1:3])
        margin = number(f"episode path[{k}] margin", row[3], -NO_SUPPORT, NO_SUPPORT)
        out.append((tilt, x, y, margin))
    return tuple(out)


def min_margin(path: Sequence[Sample]) -> float:
    """The closest the centre of mass came to leaving the support (m); nan without samples."""
    return min((s[3] for s in path), default=float("nan"))


def disagreement(a: Sequence[Sample], b: Sequence[Sample]) -> tuple[float, float]:
    """How far two plays of one motion part (same playback and start, e.g. two engines):
    the RMS difference of their centre-of-mass tracks (m) and torso tilts (deg) over the
    samples both reached; nan when they share none."""
    n = min(len(a), len(b))
    if n == 0:
        return float("nan"), float("nan")
    x, y = np.array(a[:n], dtype=float), np.array(b[:n], dtype=float)
    com = x[:, 1:3] - y[:, 1:3]
    com_rms = float(np.sqrt(np.mean(np.sum(com**2, axis=1))))
    tilt_rms = float(np.sqrt(np.mean((x[:, 0] - y[:, 0]) ** 2)))
    return com_rms, tilt_rms
