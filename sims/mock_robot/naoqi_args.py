"""NAOqi's argument conventions (ALValue): a joint, a chain or a list of names; one value
or a list per joint. Parsed once here so every mock ALMotion method refuses bad input
the same way, naming what is wrong, before anything moves.

The mock models the 24 joints without the hands, so ``Body`` is those 24 (NAOqi's 26
minus LHand and RHand) and a hand is refused by name.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from models.errors import InputError
from models.files import is_number
from models.robot.joints import JOINT_NAMES

_INDEX = {n: i for i, n in enumerate(JOINT_NAMES)}
CHAINS: dict[str, tuple[str, ...]] = {
    "Body": JOINT_NAMES,
    "BodyJoints": JOINT_NAMES,
    "Joints": JOINT_NAMES,
    "JointActuators": JOINT_NAMES,
    "Head": JOINT_NAMES[0:2],
    "LArm": JOINT_NAMES[2:7],
    "LLeg": JOINT_NAMES[7:13],
    "RLeg": JOINT_NAMES[13:19],
    "RArm": JOINT_NAMES[19:24],
}
MAX_KNOTS = 100_000


def joint_indices(names: Any) -> list[int]:
    """Indices (genome order) of a joint name, a chain name, or a list of either."""
    items = [names] if isinstance(names, str) else names
    if not isinstance(items, list | tuple) or not items:
        raise InputError(f"names must be a joint or chain name or a list of them, got {names!r}")
    out: list[int] = []
    for name in items:
        if not isinstance(name, str):
            raise InputError(f"names: {name!r} is not a string")
        if name in CHAINS:
            out.extend(_INDEX[n] for n in CHAINS[name])
        elif name in _INDEX:
            out.append(_INDEX[name])
        elif name in ("LHand", "RHand"):
            raise InputError(f"names: {name} is not modelled by the mock robot")
        else:
            raise InputError(f"names: unknown joint or chain {name!r}")
    if len(set(out)) != len(out):
        raise InputError("names: a joint is named twice")
    return out


def values(what: str, data: Any, n: int) -> np.ndarray:
    """One number per joint: a single number is given to all ``n`` joints."""
    if is_number(data):
        return np.full(n, float(data))
    if not isinstance(data, list | tuple) or len(data) != n:
        raise InputError(f"{what}: expected one number or {n}, got {data!r}")
    for v in data:
        if not is_number(v):
            raise InputError(f"{what}: {v!r} is not a number")
    return np.array(data, dtype=float)


def fraction(what: str, data: Any) -> float:
    if not is_number(data) or not 0.0 < data <= 1.0:
        raise InputError(f"{what}: must be a number in (0, 1], got {data!r}")
    return float(data)


def _per_joint(what: str, data: Any, n: int) -> list[list[float]]:
    """``n`` lists of numbers; for one joint a bare number or list is enough."""
    if n == 1 and (is_number(data) or (isinstance(data, list) and all(map(is_number, data)))):
        data = [data]
    if not isinstance(data, list | tuple) or len(data) != n:
        raise InputError(f"{what}: expected a list per joint ({n}), got {data!r}"[:300])
    out = []
    for i, item in enumerate(data):
        row = [item] if is_number(item) else item
        if not isinstance(row, list | tuple) or not row or len(row) > MAX_KNOTS:
            raise InputError(f"{what}[{i}]: expected a number or a non-empty list of numbers")
        if not all(is_number(v) for v in row):
            raise InputError(f"{what}[{i}]: every entry must be a number")
        out.append([float(v) for v in row])
    return out


def _shared(time_lists: Any, angles: list[list[float]]) -> bool:
    """A flat list of times with as many entries as every joint has angles."""
    return (
        isinstance(time_lists, list | tuple)
        and all(is_number(t) for t in time_lists)
        and all(len(a) == len(time_lists) for a in angles)
        and not all(len(a) == 1 for a in angles)
    )


def trajectories(
    angle_lists: Any, time_lists: Any, n: int
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """angleInterpolation's ``angleLists`` and ``timeLists`` for ``n`` joints: per joint a
    number or a list, as many times as angles, each time after 0 and the one before. As in
    NAOqi, one time (or one list of times) may serve every joint."""
    angles = _per_joint("angleLists", angle_lists, n)
    if n > 1 and is_number(time_lists):
        time_lists = [time_lists] * n
    elif n > 1 and _shared(time_lists, angles):
        time_lists = [list(time_lists)] * n
    times = _per_joint("timeLists", time_lists, n)
    for i, (a, t) in enumerate(zip(angles, times, strict=True)):
        if len(a) != len(t):
            raise InputError(f"joint {i}: {len(a)} angles but {len(t)} times")
        if t[0] <= 0 or any(t1 <= t0 for t0, t1 in itertools.pairwise(t)):
            raise InputError(f"timeLists[{i}]: times must be positive and increasing")
    return [np.array(t) for t in times], [np.array(a) for a in angles]
