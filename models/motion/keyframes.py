"""A keyframe motion: 4 poses of the 24 modelled joints and the time to reach each.

File format ``dualsim.motion/1`` (JSON)::

    {"format": "dualsim.motion/1",
     "joints": [24 joint names in genome order],
     "keyframes": [[24 angles in rad] x 4],
     "durations": [4 seconds]}

The content hash covers the joint order, angles and durations (rounded to
1e-9), not the file's layout, so the same motion always hashes the same.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import InputError
from models.files import is_number, read_json
from models.ids import content_id
from models.robot.joints import (
    JOINT_NAMES,
    L_HIP_YAW_PITCH,
    LOWER,
    N_JOINTS,
    R_HIP_YAW_PITCH,
    UPPER,
)

FORMAT = "dualsim.motion/1"
N_KEYFRAMES = 4
#: Angles may sit this far outside a limit (float round-off in foreign tools).
LIMIT_TOLERANCE = 1e-6
MIN_DURATION = 0.01
MAX_DURATION = 60.0


@dataclass(frozen=True, eq=False)
class Motion:
    """Validated on construction; ``keyframes`` is (4, 24) rad, ``durations`` (4,) s."""

    keyframes: np.ndarray
    durations: np.ndarray

    def __post_init__(self) -> None:
        kf = np.asarray(self.keyframes, dtype=float)
        du = np.asarray(self.durations, dtype=float)
        if kf.shape != (N_KEYFRAMES, N_JOINTS):
            raise InputError(
                f"keyframes must be {N_KEYFRAMES} x {N_JOINTS} angles, got shape {kf.shape}"
            )
        if du.shape != (N_KEYFRAMES,):
            raise InputError(f"durations must be {N_KEYFRAMES} numbers, got shape {du.shape}")
        for k in range(N_KEYFRAMES):
            for j, name in enumerate(JOINT_NAMES):
                a = kf[k, j]
                if not math.isfinite(a):
                    raise InputError(f"keyframe {k + 1}, joint {name}: angle is {a}")
                if a < LOWER[j] - LIMIT_TOLERANCE or a > UPPER[j] + LIMIT_TOLERANCE:
                    raise InputError(
                        f"keyframe {k + 1}, joint {name}: angle {a:.4f} rad is outside "
                        f"[{LOWER[j]:.4f}, {UPPER[j]:.4f}]"
                    )
            if abs(kf[k, R_HIP_YAW_PITCH] - kf[k, L_HIP_YAW_PITCH]) > LIMIT_TOLERANCE:
                raise InputError(
                    f"keyframe {k + 1}: RHipYawPitch ({kf[k, R_HIP_YAW_PITCH]:.4f}) must equal "
                    f"LHipYawPitch ({kf[k, L_HIP_YAW_PITCH]:.4f}): the NAO has one motor for both"
                )
            if not math.isfinite(du[k]) or not MIN_DURATION <= du[k] <= MAX_DURATION:
                raise InputError(
                    f"duration {k + 1}: {du[k]} s is outside [{MIN_DURATION}, {MAX_DURATION}] s"
                )
        kf = np.clip(kf, LOWER, UPPER)
        kf.setflags(write=False)
        du = du.copy()
        du.setflags(write=False)
        object.__setattr__(self, "keyframes", kf)
        object.__setattr__(self, "durations", du)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Motion)
            and np.array_equal(self.keyframes, other.keyframes)
            and np.array_equal(self.durations, other.durations)
        )

    def __hash__(self) -> int:
        return hash(self.content_hash())

    def content_hash(self) -> str:
        """SHA-256 (hex) of the canonical form; stable across processes and machines."""
        canon = {
            "joints": list(JOINT_NAMES),
            "keyframes": [[round(float(a), 9) for a in row] for row in self.keyframes],
            "durations": [round(float(d), 9) for d in self.durations],
        }
        return content_id(canon, length=64)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "joints": list(JOINT_NAMES),
            "keyframes": [[float(a) for a in row] for row in self.keyframes],
            "durations": [float(d) for d in self.durations],
        }

    @classmethod
    def from_dict(cls, data: Any) -> Motion:
        """Parse the file format; every error names the field, joint or keyframe."""
        if not isinstance(data, dict):
            raise InputError("a motion must be a JSON object")
        if data.get("format") != FORMAT:
            raise InputError(f"format must be {FORMAT!r}, got {data.get('format')!r}")
        for key in ("joints", "keyframes", "durations"):
            if key not in data:
                raise InputError(f"missing field {key!r}")
        names = data["joints"]
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise InputError("joints must be a list of joint names")
        missing = [n for n in JOINT_NAMES if n not in names]
        if missing:
            raise InputError(f"joints: missing {', '.join(missing)}")
        unknown = [n for n in names if n not in JOINT_NAMES]
        if unknown:
            raise InputError(f"joints: unknown or unmodelled {', '.join(unknown)}")
        if len(names) != N_JOINTS:
            raise InputError(
                f"joints: {len(names)} names given, each of the {N_JOINTS} exactly once"
            )
        order = [names.index(n) for n in JOINT_NAMES]
        frames = data["keyframes"]
        if not isinstance(frames, list) or len(frames) != N_KEYFRAMES:
            raise InputError(f"keyframes must be a list of {N_KEYFRAMES} poses")
        rows = []
        for k, row in enumerate(frames):
            if not isinstance(row, list) or len(row) != N_JOINTS:
                raise InputError(f"keyframe {k + 1} must have {N_JOINTS} angles")
            for name, a in zip(names, row, strict=True):
                if not is_number(a):
                    raise InputError(f"keyframe {k + 1}, joint {name}: {a!r} is not a number")
            rows.append([float(row[i]) for i in order])
        durations = data["durations"]
        if not isinstance(durations, list) or len(durations) != N_KEYFRAMES:
            raise InputError(f"durations must be a list of {N_KEYFRAMES} numbers")
        for k, d in enumerate(durations):
            if not is_number(d):
                raise InputError(f"duration {k + 1}: {d!r} is not a number")
        return cls(np.array(rows), np.array(durations, dtype=float))

    @classmethod
    def load(cls, path: str | Path) -> Motion:
        data = read_json(path)
        try:
            return cls.from_dict(data)
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None

    def to_json(self) -> str:
        """The file text: one line per keyframe, so diffs and reviews stay readable."""
        d = self.to_dict()
        rows = ",\n    ".join(json.dumps(row) for row in d["keyframes"])
        return (
            "{\n"
            f'  "format": {json.dumps(d["format"])},\n'
            f'  "joints": {json.dumps(d["joints"])},\n'
            f'  "keyframes": [\n    {rows}\n  ],\n'
            f'  "durations": {json.dumps(d["durations"])}\n'
            "}\n"
        )

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_json(), "utf-8")


def sample_kick() -> Motion:
    """The shipped, hand-made kick (``models/data/motions/sample_kick.json``)."""
    from importlib import resources

    text = resources.files("models").joinpath("data/motions/sample_kick.json").read_text("utf-8")
    return Motion.from_dict(json.loads(text))
