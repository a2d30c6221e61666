"""The paper's 416-bit genome and its decoding into a Motion.

Bit order (bit 0 first; each 4-bit gene most significant bit first, so every
gene is exactly one hex digit of the 104-digit hex form):

====================  =====================================================
bits                  gene
====================  =====================================================
0 .. 383              level of joint j at keyframe k, at bit 4 (24 k + j);
                      joints in :data:`models.robot.joints.JOINT_NAMES` order
384 .. 399            restriction r_k of keyframe k, at bit 384 + 4 k
400 .. 415            duration value v_k of keyframe k, at bit 400 + 4 k
====================  =====================================================

Decoding (docs/design.md, "The motion and the fitness"): keyframe k's range for each joint is
shrunk towards the neutral pose n (StandInit) by ``1 + r_k``,
``[n - (n - lo)/(1 + r_k), n + (hi - n)/(1 + r_k)]``, and level 0..15 maps
linearly across it; ``d_k = d_min + v_k d_step``. RHipYawPitch's genes are
kept (the length stays 416) but ignored: it copies LHipYawPitch.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from models.errors import InputError
from models.motion.keyframes import N_KEYFRAMES, Motion
from models.robot.joints import L_HIP_YAW_PITCH, LOWER, N_JOINTS, R_HIP_YAW_PITCH, STAND_INIT, UPPER

GENE_BITS = 4
LEVELS = 2**GENE_BITS
N_ANGLE_GENES = N_KEYFRAMES * N_JOINTS
N_GENES = N_ANGLE_GENES + 2 * N_KEYFRAMES
N_BITS = N_GENES * GENE_BITS
HEX_DIGITS = N_BITS // 4
_HEX = re.compile(r"[0-9a-fA-F]*")


@dataclass(frozen=True)
class GenomeCoding:
    """How genes map to angles and durations; the defaults are the paper's
    (docs/reference/motion.md)."""

    d_min: float = 0.1
    d_step: float = 0.1

    def durations(self, values: np.ndarray) -> np.ndarray:
        return self.d_min + self.d_step * np.asarray(values, dtype=float)


DEFAULT_CODING = GenomeCoding()


def genes_from_bits(bits: np.ndarray) -> np.ndarray:
    """(416,) of 0/1 -> (104,) gene values 0..15."""
    bits = np.asarray(bits)
    if bits.shape != (N_BITS,):
        raise InputError(f"a genome has {N_BITS} bits, got {bits.size}")
    if not np.isin(bits, (0, 1)).all():
        raise InputError("genome bits must be 0 or 1")
    weights = 1 << np.arange(GENE_BITS - 1, -1, -1)
    return (bits.reshape(N_GENES, GENE_BITS).astype(np.int64) * weights).sum(axis=1)


def bits_from_genes(genes: np.ndarray) -> np.ndarray:
    genes = np.asarray(genes, dtype=np.int64)
    shifts = np.arange(GENE_BITS - 1, -1, -1)
    return ((genes[:, None] >> shifts) & 1).astype(np.uint8).reshape(-1)


def from_hex(text: str) -> np.ndarray:
    """104 hex digits -> (416,) bits. Whitespace around is ignored."""
    text = text.strip()
    if not _HEX.fullmatch(text):
        bad = next(c for c in text if c not in "0123456789abcdefABCDEF")
        raise InputError(f"genome hex has a non-hex character {bad!r}")
    if len(text) != HEX_DIGITS:
        raise InputError(f"genome hex must be {HEX_DIGITS} digits, got {len(text)}")
    return bits_from_genes(np.array([int(c, 16) for c in text]))


def to_hex(bits: np.ndarray) -> str:
    return "".join(f"{g:x}" for g in genes_from_bits(bits))


def keyframe_ranges(restriction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-keyframe joint ranges (4, 24) lo and hi for restriction values r (4,)."""
    shrink = 1.0 / (1.0 + np.asarray(restriction, dtype=float))[:, None]
    lo = STAND_INIT - (STAND_INIT - LOWER) * shrink
    hi = STAND_INIT + (UPPER - STAND_INIT) * shrink
    return lo, hi


def decode(bits: np.ndarray, coding: GenomeCoding = DEFAULT_CODING) -> Motion:
    genes = genes_from_bits(bits)
    levels = genes[:N_ANGLE_GENES].reshape(N_KEYFRAMES, N_JOINTS)
    restriction = genes[N_ANGLE_GENES : N_ANGLE_GENES + N_KEYFRAMES]
    values = genes[N_ANGLE_GENES + N_KEYFRAMES :]
    lo, hi = keyframe_ranges(restriction)
    angles = lo + (hi - lo) * levels / (LEVELS - 1)
    angles[:, R_HIP_YAW_PITCH] = angles[:, L_HIP_YAW_PITCH]
    return Motion(angles, coding.durations(values))


def restriction_values(bits: np.ndarray) -> np.ndarray:
    """The four r_k of a genome (the paper plots their mean)."""
    return genes_from_bits(bits)[N_ANGLE_GENES : N_ANGLE_GENES + N_KEYFRAMES]


def encode(motion: Motion, coding: GenomeCoding = DEFAULT_CODING) -> np.ndarray:
    """The genome whose decoding is nearest to ``motion``.

    Per keyframe, every restriction r is tried and the one with the least squared angle
    error (levels rounded to nearest) wins, the smaller r on a tie; durations round to
    the nearest value. RHipYawPitch's genes copy LHipYawPitch's.
    """
    levels = np.zeros((N_KEYFRAMES, N_JOINTS), dtype=np.int64)
    restriction = np.zeros(N_KEYFRAMES, dtype=np.int64)
    for k in range(N_KEYFRAMES):
        best: tuple[float, int, np.ndarray] | None = None
        for r in range(LEVELS):
            lo, hi = keyframe_ranges(np.array([r]))
            span = hi[0] - lo[0]
            lev = np.clip(
                np.rint((motion.keyframes[k] - lo[0]) / span * (LEVELS - 1)), 0, LEVELS - 1
            )
            err = float(np.sum((lo[0] + span * lev / (LEVELS - 1) - motion.keyframes[k]) ** 2))
            if best is None or err < best[0] - 1e-15:
                best = (err, r, lev)
        if best is None:
            raise AssertionError("unreachable: LEVELS > 0 restrictions were tried")
        _, restriction[k], levels[k] = best
    levels[:, R_HIP_YAW_PITCH] = levels[:, L_HIP_YAW_PITCH]
    values = np.clip(np.rint((motion.durations - coding.d_min) / coding.d_step), 0, LEVELS - 1)
    genes = np.concatenate([levels.reshape(-1), restriction, values.astype(np.int64)])
    return bits_from_genes(genes)
