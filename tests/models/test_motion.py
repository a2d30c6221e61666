"""models.motion.keyframes: the Motion type, its file format dualsim.motion/1 and the content hash."""

from __future__ import annotations

import json
import math
import random
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.motion.keyframes import Motion, sample_kick
from models.robot.joints import JOINT_NAMES, LOWER, STAND_INIT, UPPER

FORMAT = "dualsim.motion/1"
J = {name: i for i, name in enumerate(JOINT_NAMES)}
RHYP, LHYP = 13, 7

FAST = settings(max_examples=30, deadline=None)


def make_motion() -> Motion:
    """Four distinct, valid poses (fractions of each joint's range), coupled hips."""
    fracs = (0.2, 0.4, 0.65, 0.9)
    kf = np.array([LOWER + f * (UPPER - LOWER) for f in fracs])
    return Motion(kf, np.array([0.3, 0.5, 0.7, 1.1]))


def motion_dict() -> dict:
    return make_motion().to_dict()


def shuffled(d: dict, seed: int = 3) -> dict:
    """The same motion with its joints (and every row) in another order."""
    perm = list(range(24))
    random.Random(seed).shuffle(perm)
    assert perm != list(range(24))
    return {
        **d,
        "joints": [d["joints"][i] for i in perm],
        "keyframes": [[row[i] for i in perm] for row in d["keyframes"]],
    }


def put(d: dict, k: int, name: str, value) -> dict:
    """Copy of the file dict with keyframe ``k`` (1-based), joint ``name`` set."""
    out = json.loads(json.dumps(d))
    out["keyframes"][k - 1][out["joints"].index(name)] = value
    return out


# --- round trips -----------------------------------------------------------------------


def test_to_dict_layout():
    d = make_motion().to_dict()
    assert d["format"] == FORMAT
    assert d["joints"] == list(JOINT_NAMES)
    assert len(d["keyframes"]) == 4
    assert all(len(row) == 24 for row in d["keyframes"])
    assert d["durations"] == [0.3, 0.5, 0.7, 1.1]
    json.dumps(d)  # plain JSON types only


def test_dict_round_trip():
    m = make_motion()
    assert Motion.from_dict(m.to_dict()) == m


def test_json_round_trip_via_file(tmp_path):
    m = make_motion()
    p = tmp_path / "m.json"
    p.write_text(m.to_json(), "utf-8")
    assert json.loads(p.read_text())["format"] == FORMAT
    assert Motion.load(p) == m
    assert Motion.load(str(p)) == m


def test_save_load(tmp_path):
    m = sample_kick()
    p = tmp_path / "kick.json"
    m.save(p)
    back = Motion.load(p)
    assert back == m
    np.testing.assert_array_equal(back.keyframes, m.keyframes)
    np.testing.assert_array_equal(back.durations, m.durations)


@FAST
@given(st.lists(st.floats(0.0, 1.0), min_size=96, max_size=96), st.integers(0, 10**6))
def test_file_round_trip_is_exact_for_any_motion(fracs, seed):
    f = np.array(fracs).reshape(4, 24)
    kf = LOWER + f * (UPPER - LOWER)
    kf[:, RHYP] = kf[:, LHYP]
    m = Motion(kf, np.array([0.01, 0.1 + seed * 1e-5, 1.0, 60.0]))
    assert Motion.from_dict(json.loads(m.to_json())) == m
    assert Motion.from_dict(shuffled(m.to_dict(), seed)) == m


def test_sample_kick_is_valid_and_first_joint_is_head_yaw():
    m = sample_kick()
    np.testing.assert_allclose(m.durations, [1.1, 1.0, 0.3, 0.5])
    # Kick leg in keyframe 3 (values from the file): RHipPitch -0.9571, RKneePitch 0.5309.
    assert m.keyframes[2, J["RHipPitch"]] == pytest.approx(-0.9571)
    assert m.keyframes[2, J["RKneePitch"]] == pytest.approx(0.5309)


def test_shuffled_joints_are_reordered():
    d = motion_dict()
    d = put(d, 2, "HeadYaw", 0.5)
    d = put(d, 4, "RAnkleRoll", -0.25)
    m = Motion.from_dict(shuffled(d))
    assert m == Motion.from_dict(d)
    # By position in the documented order: HeadYaw is 0, RAnkleRoll 18.
    assert m.keyframes[1, 0] == 0.5
    assert m.keyframes[3, 18] == -0.25


def test_shuffled_joints_errors_name_the_right_joint():
    d = put(motion_dict(), 3, "HeadPitch", 1.5)  # beyond HeadPitch's 0.514872
    with pytest.raises(InputError, match=r"keyframe 3, joint HeadPitch\b"):
        Motion.from_dict(shuffled(d))


# --- validation -------------------------------------------------------------------------


@pytest.mark.parametrize("tag", ["dualsim.motion/2", "", None, "dualsim.motion"])
def test_wrong_format_tag(tag):
    d = motion_dict()
    d["format"] = tag
    with pytest.raises(InputError, match="format"):
        Motion.from_dict(d)


def test_missing_format_tag():
    d = motion_dict()
    del d["format"]
    with pytest.raises(InputError, match="format"):
        Motion.from_dict(d)


@pytest.mark.parametrize("field", ["joints", "keyframes", "durations"])
def test_missing_field(field):
    d = motion_dict()
    del d[field]
    with pytest.raises(InputError, match=f"missing field '{field}'"):
        Motion.from_dict(d)


def test_not_an_object():
    with pytest.raises(InputError, match="object"):
        Motion.from_dict([1, 2, 3])


@pytest.mark.parametrize("name", ["LAnkleRoll", "HeadYaw", "RWristYaw"])
def test_missing_joint_is_named(name):
    d = motion_dict()
    i = d["joints"].index(name)
    d["joints"].pop(i)
    for row in d["keyframes"]:
        row.pop(i)
    with pytest.raises(InputError, match=rf"missing {name}\b"):
        Motion.from_dict(d)


@pytest.mark.parametrize("extra", ["LHand", "Foo"])
def test_unknown_joint_is_named(extra):
    d = motion_dict()
    d["joints"].append(extra)
    for row in d["keyframes"]:
        row.append(0.0)
    with pytest.raises(InputError, match=rf"unknown.*{extra}"):
        Motion.from_dict(d)


def test_duplicate_joint():
    d = motion_dict()
    d["joints"].append("HeadYaw")
    for row in d["keyframes"]:
        row.append(0.0)
    with pytest.raises(InputError, match="joints"):
        Motion.from_dict(d)


def test_nan_angle_names_keyframe_and_joint():
    d = put(motion_dict(), 3, "LKneePitch", float("nan"))
    with pytest.raises(InputError, match=r"keyframe 3, joint LKneePitch\b.*nan"):
        Motion.from_dict(d)


def test_nan_angle_in_a_file(tmp_path):
    d = put(motion_dict(), 2, "RHipRoll", float("nan"))
    p = tmp_path / "nan.json"
    p.write_text(json.dumps(d))  # writes a bare NaN, which Python's json reads back
    assert "NaN" in p.read_text()
    with pytest.raises(InputError, match=r"keyframe 2, joint RHipRoll\b"):
        Motion.load(p)


@pytest.mark.parametrize("value", [float("inf"), float("-inf")])
def test_infinite_angle(value):
    d = put(motion_dict(), 1, "HeadYaw", value)
    with pytest.raises(InputError, match=r"keyframe 1, joint HeadYaw\b"):
        Motion.from_dict(d)


@pytest.mark.parametrize(
    ("k", "name", "value"),
    [
        (2, "LKneePitch", 2.5),  # upper 2.11255
        (4, "LKneePitch", -0.2),  # lower -0.0923279
        (1, "RElbowRoll", -0.1),  # RElbowRoll is [0.0349066, 1.54462]
        (3, "LElbowRoll", 0.0),  # LElbowRoll is [-1.54462, -0.0349066]
        (2, "RKneePitch", 2.1300),  # right knee: doc range up to 2.12005
        (1, "HeadPitch", 0.52),  # upper 0.514872
    ],
)
def test_angle_outside_limits_names_keyframe_and_joint(k, name, value):
    d = put(motion_dict(), k, name, value)
    with pytest.raises(InputError, match=rf"keyframe {k}, joint {name}\b.*outside"):
        Motion.from_dict(d)


def test_right_knee_has_its_own_range():
    # 2.115 is beyond the left knee's upper limit 2.11255, within the right's 2.12005.
    kf = np.tile(STAND_INIT, (4, 1))
    kf[0, J["RKneePitch"]] = 2.115
    Motion(kf, np.ones(4))
    kf[0, J["LKneePitch"]] = 2.115
    with pytest.raises(InputError, match="joint LKneePitch"):
        Motion(kf, np.ones(4))


def test_limit_tolerance_is_tiny_and_clips():
    kf = np.tile(STAND_INIT, (4, 1))
    j = J["HeadYaw"]
    kf[0, j] = 2.08567 + 5e-7
    m = Motion(kf, np.ones(4))
    assert m.keyframes[0, j] == pytest.approx(2.08567, abs=1e-12)
    kf[0, j] = 2.08567 + 1e-4
    with pytest.raises(InputError, match="keyframe 1, joint HeadYaw"):
        Motion(kf, np.ones(4))


@pytest.mark.parametrize("n", [3, 5, 0])
def test_wrong_number_of_keyframes(n):
    d = motion_dict()
    d["keyframes"] = (d["keyframes"] * 2)[:n]
    with pytest.raises(InputError, match="keyframes"):
        Motion.from_dict(d)


def test_keyframe_with_wrong_number_of_angles():
    d = motion_dict()
    d["keyframes"][2] = d["keyframes"][2][:23]
    with pytest.raises(InputError, match="keyframe 3"):
        Motion.from_dict(d)


@pytest.mark.parametrize("value", ["0.1", None, True, [0.0], {"a": 1}])
def test_non_number_angle_names_keyframe_and_joint(value):
    d = put(motion_dict(), 4, "LWristYaw", value)
    with pytest.raises(InputError, match=r"keyframe 4, joint LWristYaw\b.*not a number"):
        Motion.from_dict(d)


@pytest.mark.parametrize("value", [0.0, -1.0, 0.005, 60.5, 1000.0, float("nan")])
def test_duration_out_of_range(value):
    d = motion_dict()
    d["durations"][1] = value
    with pytest.raises(InputError, match=r"duration 2\b"):
        Motion.from_dict(d)


@pytest.mark.parametrize("value", [0.01, 60.0])
def test_duration_bounds_are_inclusive(value):
    d = motion_dict()
    d["durations"][3] = value
    assert Motion.from_dict(d).durations[3] == value


@pytest.mark.parametrize("value", ["1", None, True])
def test_non_number_duration(value):
    d = motion_dict()
    d["durations"][0] = value
    with pytest.raises(InputError, match=r"duration 1\b"):
        Motion.from_dict(d)


def test_wrong_number_of_durations():
    d = motion_dict()
    d["durations"] = [0.5, 0.5, 0.5]
    with pytest.raises(InputError, match="durations"):
        Motion.from_dict(d)


def test_hip_yaw_pitch_must_match():
    d = motion_dict()
    d = put(d, 3, "LHipYawPitch", -0.2)
    d = put(d, 3, "RHipYawPitch", 0.0)
    with pytest.raises(InputError, match=r"keyframe 3\b.*RHipYawPitch.*LHipYawPitch"):
        Motion.from_dict(d)


def test_constructor_checks_shapes():
    with pytest.raises(InputError, match="keyframes"):
        Motion(np.zeros((3, 24)), np.ones(4))
    with pytest.raises(InputError, match="keyframes"):
        Motion(np.zeros((4, 26)), np.ones(4))
    with pytest.raises(InputError, match="durations"):
        Motion(np.tile(STAND_INIT, (4, 1)), np.ones(5))


def test_not_json_file(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"format": "dualsim.motion/1", ')
    with pytest.raises(InputError, match="not JSON") as exc:
        Motion.load(p)
    assert "bad.json" in str(exc.value)


def test_missing_file(tmp_path):
    p = tmp_path / "nowhere.json"
    with pytest.raises(InputError, match="cannot read") as exc:
        Motion.load(p)
    assert "nowhere.json" in str(exc.value)


def test_non_utf8_file_is_an_input_error(tmp_path):
    # A binary or Latin-1 file is not a motion file: one InputError naming the file, not a
    # UnicodeDecodeError (the CLI turns only InputError into its one-line exit-2 error).
    p = tmp_path / "binary.json"
    p.write_bytes(b"\xff\xfe\x00\x81 not a motion")
    with pytest.raises(InputError, match=r"binary\.json"):
        Motion.load(p)


def test_huge_integer_angle_is_an_input_error():
    # JSON integers have no size limit; 1e400 written out as an integer is not an angle.
    d = put(motion_dict(), 2, "LHipRoll", 10**400)
    with pytest.raises(InputError, match=r"keyframe 2, joint LHipRoll\b"):
        Motion.from_dict(d)


def test_load_error_names_file_and_joint(tmp_path):
    p = tmp_path / "wrong.json"
    p.write_text(json.dumps(put(motion_dict(), 2, "RAnklePitch", 3.0)))
    with pytest.raises(InputError, match=r"wrong\.json.*keyframe 2, joint RAnklePitch"):
        Motion.load(p)


# --- identity ---------------------------------------------------------------------------


def test_content_hash_is_sha256_hex():
    h = make_motion().content_hash()
    assert re.fullmatch(r"[0-9a-f]{64}", h)


def test_content_hash_is_stable():
    a, b = make_motion(), make_motion()
    assert a is not b
    assert a.content_hash() == b.content_hash()
    assert hash(a) == hash(b)
    assert Motion.from_dict(json.loads(a.to_json())).content_hash() == a.content_hash()
    assert Motion.from_dict(shuffled(a.to_dict())).content_hash() == a.content_hash()


@pytest.mark.world
def test_content_hash_is_stable_across_processes():
    code = "from models.motion.keyframes import sample_kick; print(sample_kick().content_hash())"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == sample_kick().content_hash()


@pytest.mark.parametrize(("k", "name"), [(1, "HeadYaw"), (4, "RWristYaw"), (2, "LKneePitch")])
def test_content_hash_changes_with_one_angle(k, name):
    d = motion_dict()
    base = Motion.from_dict(d)
    i = d["joints"].index(name)
    d["keyframes"][k - 1][i] += 1e-6
    changed = Motion.from_dict(d)
    assert changed.content_hash() != base.content_hash()
    assert changed != base


def test_content_hash_changes_with_a_duration():
    d = motion_dict()
    base = Motion.from_dict(d)
    d["durations"][2] += 1e-6
    assert Motion.from_dict(d).content_hash() != base.content_hash()


def test_content_hash_ignores_changes_below_rounding():
    kf = np.tile(STAND_INIT, (4, 1))
    kf[0, J["HeadYaw"]] = 0.1
    a = Motion(kf, np.ones(4))
    kf[0, J["HeadYaw"]] = 0.1 + 1e-13
    b = Motion(kf, np.ones(4))
    assert a.content_hash() == b.content_hash()


def test_equality():
    a = make_motion()
    assert a == Motion(a.keyframes.copy(), a.durations.copy())
    assert a != sample_kick()
    assert a != Motion(a.keyframes, a.durations * 1.01)
    assert a != "not a motion"
    assert a != a.to_dict()
    assert len({a, make_motion(), sample_kick()}) == 2


def test_motion_is_a_snapshot_of_its_input():
    kf = np.tile(STAND_INIT, (4, 1))
    du = np.array([0.5, 0.5, 0.5, 0.5])
    m = Motion(kf, du)
    h = m.content_hash()
    kf[0, 0] = 1.0
    du[0] = 9.0
    assert m.keyframes[0, 0] == 0.0
    assert m.durations[0] == 0.5
    assert m.content_hash() == h
    with pytest.raises(ValueError):
        m.keyframes[0, 0] = 1.0
    with pytest.raises(ValueError):
        m.durations[0] = 1.0


def test_keyframes_hold_floats_from_integer_input():
    d = motion_dict()
    d = put(d, 1, "HeadYaw", 1)  # an int in JSON is a number too
    m = Motion.from_dict(d)
    assert m.keyframes.dtype == np.float64
    assert m.keyframes[0, 0] == 1.0
    assert not math.isnan(m.keyframes.sum())
