"""models.motion.genome: the 416-bit genome, its hex form, decoding and encoding.

Expected values come from the documented definition (docs/reference/motion.md, the module
docstring) written out independently here, or are hand-computed numbers.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.motion.genome import (
    decode,
    encode,
    from_hex,
    genes_from_bits,
    restriction_values,
    to_hex,
)
from models.motion.keyframes import Motion
from models.robot.joints import JOINT_NAMES, LOWER, STAND_INIT, UPPER

N_BITS = 416
N_GENES = 104
HEX = "0123456789abcdef"
J = {name: i for i, name in enumerate(JOINT_NAMES)}
RHYP = 13  # RHipYawPitch's index in the documented order
LHYP = 7  # LHipYawPitch's index

FAST = settings(max_examples=40, deadline=None)


def bits_of(genes) -> np.ndarray:
    """Genes (0..15 each) -> bits, each gene most significant bit first (by hand)."""
    return np.array([int(c) for g in genes for c in format(int(g), "04b")], dtype=np.uint8)


def genome(levels=0, restriction=0, values=0) -> list[int]:
    """104 genes: ``levels`` (scalar or 4x24), ``restriction`` and ``values`` (scalar or 4)."""
    lv = np.broadcast_to(np.asarray(levels), (4, 24))
    r = np.broadcast_to(np.asarray(restriction), (4,))
    v = np.broadcast_to(np.asarray(values), (4,))
    genes = [int(lv[k, j]) for k in range(4) for j in range(24)]
    return genes + [int(x) for x in r] + [int(x) for x in v]


genes_st = st.lists(st.integers(0, 15), min_size=N_GENES, max_size=N_GENES)
bits_st = st.binary(min_size=N_BITS // 8, max_size=N_BITS // 8).map(
    lambda raw: [int(c) for byte in raw for c in format(byte, "08b")]
)


# --- hex form and bits ---------------------------------------------------------------


@FAST
@given(bits_st)
def test_hex_round_trip(bits):
    b = np.array(bits, dtype=np.uint8)
    text = to_hex(b)
    assert len(text) == 104
    assert set(text) <= set(HEX)
    np.testing.assert_array_equal(from_hex(text), b)


@FAST
@given(bits_st)
def test_hex_digit_i_is_gene_i_msb_first(bits):
    text = to_hex(np.array(bits, dtype=np.uint8))
    for i in range(N_GENES):
        expected = int("".join(str(b) for b in bits[4 * i : 4 * i + 4]), 2)
        assert int(text[i], 16) == expected


def test_from_hex_known_digits():
    text = HEX * 6 + "01234567"
    bits = from_hex(text)
    assert bits.shape == (416,)
    # "1" is 0001, "8" is 1000: most significant bit first.
    assert list(bits[4:8]) == [0, 0, 0, 1]
    assert list(bits[32:36]) == [1, 0, 0, 0]
    assert list(genes_from_bits(bits)) == [int(c, 16) for c in text]


def test_from_hex_accepts_upper_case_and_surrounding_whitespace():
    text = "A" * 50 + "f" * 54
    np.testing.assert_array_equal(from_hex(f"  {text}\n"), from_hex(text.lower()))
    assert to_hex(from_hex(text)) == text.lower()


@pytest.mark.parametrize("n", [0, 1, 103, 105, 208])
def test_from_hex_wrong_length(n):
    with pytest.raises(InputError, match=rf"104 digits, got {n}\b"):
        from_hex("a" * n)


@pytest.mark.parametrize("bad", ["g", "x", "-", " ", "é"])
def test_from_hex_non_hex_character_is_named(bad):
    text = "0" * 50 + bad + "0" * 53
    with pytest.raises(InputError, match="non-hex") as exc:
        from_hex(text)
    assert repr(bad) in str(exc.value)


def test_from_hex_non_hex_in_a_short_string_is_reported():
    with pytest.raises(InputError, match="'z'"):
        from_hex("12z")


@pytest.mark.parametrize("n", [0, 415, 417, 104])
def test_genes_from_bits_wrong_size(n):
    with pytest.raises(InputError, match=rf"416 bits, got {n}\b"):
        genes_from_bits(np.zeros(n, dtype=np.uint8))


def test_genes_from_bits_rejects_2d():
    with pytest.raises(InputError, match="416 bits"):
        genes_from_bits(np.zeros((104, 4), dtype=np.uint8))


@pytest.mark.parametrize("bad", [2, -1, 0.5])
def test_genes_from_bits_rejects_non_binary(bad):
    bits = np.zeros(416)
    bits[200] = bad
    with pytest.raises(InputError, match="0 or 1"):
        genes_from_bits(bits)


@FAST
@given(genes_st)
def test_genes_from_bits_inverts_hand_packing(genes):
    assert list(genes_from_bits(bits_of(genes))) == genes


# --- decoding --------------------------------------------------------------------------


@FAST
@given(bits_st)
def test_decoded_angles_within_limits_and_durations_in_range(bits):
    m = decode(np.array(bits, dtype=np.uint8))
    assert isinstance(m, Motion)
    assert m.keyframes.shape == (4, 24)
    assert (m.keyframes >= LOWER).all()
    assert (m.keyframes <= UPPER).all()
    assert ((m.durations >= 0.1 - 1e-12) & (m.durations <= 1.6 + 1e-12)).all()


@FAST
@given(genes_st)
def test_decoding_follows_the_documented_formula(genes):
    m = decode(bits_of(genes))
    for k in range(4):
        r = genes[96 + k]
        for j in range(24):
            level = genes[24 * k + (LHYP if j == RHYP else j)]
            n, lo, hi = STAND_INIT[j], LOWER[j], UPPER[j]
            a = n - (n - lo) / (1 + r)
            b = n + (hi - n) / (1 + r)
            assert m.keyframes[k, j] == pytest.approx(a + (b - a) * level / 15, abs=1e-12)
        assert m.durations[k] == pytest.approx(0.1 + 0.1 * genes[100 + k], abs=1e-12)


def test_full_range_level_0_is_lower_limit_and_15_upper_limit():
    low = decode(bits_of(genome(levels=0, restriction=0)))
    high = decode(bits_of(genome(levels=15, restriction=0)))
    for k in range(4):
        np.testing.assert_allclose(low.keyframes[k], LOWER, rtol=0, atol=1e-12)
        np.testing.assert_allclose(high.keyframes[k], UPPER, rtol=0, atol=1e-12)
    # A few limits by hand (rad), so a wrong joint table shows too.
    assert low.keyframes[0, J["HeadYaw"]] == pytest.approx(-2.08567, abs=1e-9)
    assert high.keyframes[0, J["LKneePitch"]] == pytest.approx(2.11255, abs=1e-9)
    assert high.keyframes[3, J["RKneePitch"]] == pytest.approx(2.12005, abs=1e-9)
    assert low.keyframes[2, J["LElbowRoll"]] == pytest.approx(-1.54462, abs=1e-9)
    assert high.keyframes[1, J["RElbowRoll"]] == pytest.approx(1.54462, abs=1e-9)


# (joint, range with r = 15 computed by hand from n, lo, hi)
R15 = [
    ("HeadYaw", -0.130354375, 0.130354375),  # n 0, limits +-2.08567
    ("LKneePitch", 0.650479495, 0.78828436375),  # n 0.699999988, [-0.0923279, 2.11255]
    ("LElbowRoll", -1.043413628125, -0.949056540625),  # n -1.00999987, [-1.54462, -0.0349066]
    ("LShoulderPitch", 1.18214571875, 1.44285446875),  # n 1.4000001, +-2.08567
    ("RShoulderRoll", -0.364153164375, -0.261615101875),  # n -0.300000042, [-1.32645, 0.314159]
]


@pytest.mark.parametrize(("name", "lo", "hi"), R15)
def test_restriction_15_range_by_hand(name, lo, hi):
    j = J[name]
    low = decode(bits_of(genome(levels=0, restriction=15)))
    high = decode(bits_of(genome(levels=15, restriction=15)))
    for k in range(4):
        assert low.keyframes[k, j] == pytest.approx(lo, abs=1e-9)
        assert high.keyframes[k, j] == pytest.approx(hi, abs=1e-9)


def test_restriction_applies_to_its_own_keyframe_only():
    # r_2 (gene 97) = 15, the others 0; every level 15.
    m = decode(bits_of(genome(levels=15, restriction=[0, 15, 0, 0])))
    j = J["HeadYaw"]
    assert m.keyframes[0, j] == pytest.approx(2.08567, abs=1e-9)
    assert m.keyframes[1, j] == pytest.approx(0.130354375, abs=1e-9)
    assert m.keyframes[2, j] == pytest.approx(2.08567, abs=1e-9)
    assert m.keyframes[3, j] == pytest.approx(2.08567, abs=1e-9)


@pytest.mark.parametrize("name", ["HeadYaw", "LHipPitch", "RAnklePitch", "RElbowRoll"])
def test_level_mapping_is_linear(name):
    j = J[name]
    lo, hi = LOWER[j], UPPER[j]
    for level in (1, 5, 8, 14):
        m = decode(bits_of(genome(levels=level, restriction=0)))
        assert m.keyframes[2, j] == pytest.approx(lo + level / 15 * (hi - lo), abs=1e-12)


def test_level_5_full_range_by_hand():
    m = decode(bits_of(genome(levels=5, restriction=0)))
    # HeadYaw: -2.08567 + 5/15 * 4.17134
    assert m.keyframes[0, J["HeadYaw"]] == pytest.approx(-0.6952233333, abs=1e-9)
    # LKneePitch: -0.0923279 + 5/15 * 2.2048779
    assert m.keyframes[0, J["LKneePitch"]] == pytest.approx(0.6426314, abs=1e-9)


def test_gene_24k_plus_j_is_joint_j_of_keyframe_k():
    k, j = 2, J["LKneePitch"]  # gene 58
    genes = genome(levels=0, restriction=0)
    genes[24 * k + j] = 15
    m = decode(bits_of(genes))
    expected = np.tile(LOWER, (4, 1))
    expected[k, j] = 2.11255
    np.testing.assert_allclose(m.keyframes, expected, rtol=0, atol=1e-9)


def test_gene_i_is_hex_digit_i():
    # gene 24*1 + 0 (HeadYaw at keyframe 2) = f, everything else 0.
    text = "0" * 24 + "f" + "0" * 79
    m = decode(from_hex(text))
    assert m.keyframes[1, J["HeadYaw"]] == pytest.approx(2.08567, abs=1e-9)
    assert m.keyframes[0, J["HeadYaw"]] == pytest.approx(-2.08567, abs=1e-9)
    assert m.keyframes[1, J["HeadPitch"]] == pytest.approx(-0.671952, abs=1e-9)


@pytest.mark.parametrize(("v", "d"), [(0, 0.1), (15, 1.6), (7, 0.8), (1, 0.2), (9, 1.0)])
def test_duration_decoding(v, d):
    m = decode(bits_of(genome(values=v)))
    np.testing.assert_allclose(m.durations, [d] * 4, rtol=0, atol=1e-12)


def test_duration_genes_map_to_their_own_keyframe():
    m = decode(from_hex("0" * 96 + "0000" + "0f73"))
    np.testing.assert_allclose(m.durations, [0.1, 1.6, 0.8, 0.4], rtol=0, atol=1e-12)


@FAST
@given(genes_st, st.lists(st.integers(0, 15), min_size=4, max_size=4))
def test_rhipyawpitch_genes_are_ignored(genes, other):
    a = decode(bits_of(genes))
    changed = list(genes)
    for k in range(4):
        changed[24 * k + RHYP] = other[k]
    b = decode(bits_of(changed))
    assert a == b
    np.testing.assert_array_equal(a.keyframes[:, RHYP], a.keyframes[:, LHYP])


def test_rhipyawpitch_copies_lhipyawpitch_not_its_own_gene():
    genes = genome(levels=0)
    for k in range(4):
        genes[24 * k + LHYP] = 15  # LHipYawPitch at its upper limit
        genes[24 * k + RHYP] = 0
    m = decode(bits_of(genes))
    np.testing.assert_allclose(m.keyframes[:, RHYP], [0.740718] * 4, rtol=0, atol=1e-9)


@FAST
@given(bits_st)
def test_restriction_values(bits):
    b = np.array(bits, dtype=np.uint8)
    expected = [int("".join(map(str, bits[384 + 4 * k : 388 + 4 * k])), 2) for k in range(4)]
    assert list(restriction_values(b)) == expected


def test_restriction_values_by_hex():
    assert list(restriction_values(from_hex("5" * 96 + "09af" + "3333"))) == [0, 9, 10, 15]


# --- encoding --------------------------------------------------------------------------


@FAST
@given(genes_st)
def test_encode_decode_round_trip(genes):
    m = decode(bits_of(genes))
    g2 = encode(m)
    assert g2.shape == (416,)
    assert set(np.unique(g2)) <= {0, 1}
    m2 = decode(g2)
    np.testing.assert_allclose(m2.keyframes, m.keyframes, rtol=0, atol=1e-9)
    np.testing.assert_allclose(m2.durations, m.durations, rtol=0, atol=1e-12)
    # The genome may differ only in RHipYawPitch's genes (and in a restriction whose
    # range gives the same angles, which random genomes practically never hit).
    genes2 = list(genes_from_bits(g2))
    for k in range(4):
        for j in range(24):
            if j != RHYP:
                assert genes2[24 * k + j] == genes[24 * k + j] or np.isclose(
                    m2.keyframes[k, j], m.keyframes[k, j], atol=1e-9
                )
    assert genes2[100:] == genes[100:]


def _ranges(r: int):
    n = STAND_INIT
    return n - (n - LOWER) / (1 + r), n + (UPPER - n) / (1 + r)


def _best_error(target: np.ndarray) -> float:
    """Least squared error of one keyframe over every restriction and level (brute force)."""
    best = np.inf
    for r in range(16):
        lo, hi = _ranges(r)
        grid = lo[:, None] + (hi - lo)[:, None] * np.arange(16)[None, :] / 15  # (24, 16)
        best = min(best, float(((grid - target[:, None]) ** 2).min(axis=1).sum()))
    return best


coupled_angles = st.lists(st.floats(0.0, 1.0), min_size=24, max_size=24).map(
    lambda f: np.array(
        [LOWER[j] + (UPPER[j] - LOWER[j]) * f[LHYP if j == RHYP else j] for j in range(24)]
    )
)


@FAST
@given(st.lists(coupled_angles, min_size=4, max_size=4))
def test_encode_is_nearest_and_within_half_a_step(frames):
    m = Motion(np.array(frames), np.array([0.5, 0.5, 0.5, 0.5]))
    g = encode(m)
    decoded = decode(g)
    rs = restriction_values(g)
    for k in range(4):
        err = float(((decoded.keyframes[k] - m.keyframes[k]) ** 2).sum())
        assert err <= _best_error(m.keyframes[k]) + 1e-12
        lo, hi = _ranges(int(rs[k]))
        step = (hi - lo) / 15
        target = m.keyframes[k]
        inside = (target >= lo) & (target <= hi)
        e = np.abs(decoded.keyframes[k] - target)
        assert (e[inside] <= step[inside] / 2 + 1e-9).all()
        # Outside the chosen range: the nearer end.
        nearer = np.where(target < lo, lo, hi)
        np.testing.assert_allclose(decoded.keyframes[k][~inside], nearer[~inside], atol=1e-9)


def test_encode_stand_init_picks_the_tightest_restriction():
    m = Motion(np.tile(STAND_INIT, (4, 1)), np.array([0.3, 0.8, 1.0, 1.6]))
    g = encode(m)
    assert list(restriction_values(g)) == [15, 15, 15, 15]
    half_step = (UPPER - LOWER) / 16 / 15 / 2
    for k in range(4):
        assert (np.abs(decode(g).keyframes[k] - STAND_INIT) <= half_step + 1e-12).all()
    assert to_hex(g)[100:] == "279f"


def test_encode_limits_exactly():
    m = Motion(np.array([UPPER, LOWER, UPPER, LOWER]), np.array([0.1, 1.6, 0.8, 0.4]))
    g = encode(m)
    text = to_hex(g)
    assert text[:96] == "f" * 24 + "0" * 24 + "f" * 24 + "0" * 24
    assert text[96:] == "0000" + "0f73"
    np.testing.assert_allclose(decode(g).keyframes, m.keyframes, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("d", "v"), [(0.84, 7), (0.86, 8), (5.0, 15), (0.05, 0), (0.01, 0), (1.6, 15), (0.1, 0)]
)
def test_encode_duration_rounds_to_nearest_value(d, v):
    m = Motion(np.tile(STAND_INIT, (4, 1)), np.array([d, 0.5, 0.5, 0.5]))
    assert int(to_hex(encode(m))[100], 16) == v
