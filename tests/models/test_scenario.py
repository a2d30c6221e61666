"""models.task.scenario.Scenario: defaults, file parsing, validation, seeded mass factors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from models.errors import InputError
from models.task.scenario import Scenario

LINKS = [f"link{i}" for i in range(25)]


def test_defaults():
    s = Scenario()
    assert s.friction == 1.0
    assert s.mass_scale == 1.0
    assert s.mass_jitter == 0.0
    assert s.ball_offset == (0.0, 0.0)
    assert s.latency == 0.0
    assert s.seed == 0


def test_empty_dict_is_the_default():
    assert Scenario.from_dict({}) == Scenario()


def test_from_dict_sets_given_keys_and_keeps_the_rest():
    s = Scenario.from_dict({"friction": 0.5, "ball_offset": [0.1, -0.2], "seed": 7})
    assert s.friction == 0.5
    assert s.ball_offset == (0.1, -0.2)
    assert isinstance(s.ball_offset, tuple)
    assert s.seed == 7
    assert s.mass_scale == 1.0
    assert s.latency == 0.0


def test_dict_round_trip():
    s = Scenario(
        friction=0.7,
        mass_scale=1.2,
        mass_jitter=0.1,
        ball_offset=(0.02, -0.03),
        latency=0.02,
        seed=11,
    )
    d = s.to_dict()
    given = {
        "friction": 0.7,
        "mass_scale": 1.2,
        "mass_jitter": 0.1,
        "ball_offset": [0.02, -0.03],
        "latency": 0.02,
        "seed": 11,
    }
    assert {k: d[k] for k in given} == given
    defaults = Scenario().to_dict()
    assert {k: v for k, v in d.items() if k not in given} == {
        k: v for k, v in defaults.items() if k not in given
    }
    json.dumps(d)
    assert Scenario.from_dict(d) == s


def test_load(tmp_path):
    p = tmp_path / "perturb.json"
    p.write_text(json.dumps({"friction": 0.8, "latency": 0.03, "ball_offset": [0.05, 0]}))
    s = Scenario.load(p)
    assert s == Scenario(friction=0.8, latency=0.03, ball_offset=(0.05, 0.0))


@pytest.mark.parametrize("key", ["frcition", "mass", "Friction", "ball"])
def test_unknown_key_is_named(key):
    with pytest.raises(InputError, match=f"unknown key '{key}'"):
        Scenario.from_dict({key: 1.0})


def test_load_unknown_key_names_key_and_file(tmp_path):
    p = tmp_path / "typo.json"
    p.write_text(json.dumps({"friction": 1.0, "latencyy": 0.1}))
    with pytest.raises(InputError, match=r"typo\.json.*'latencyy'"):
        Scenario.load(p)


def test_load_not_json_and_missing(tmp_path):
    p = tmp_path / "broken.json"
    p.write_text("{friction: 1")
    with pytest.raises(InputError, match="not JSON"):
        Scenario.load(p)
    with pytest.raises(InputError, match="cannot read"):
        Scenario.load(tmp_path / "absent.json")


def test_load_non_utf8_file_is_an_input_error(tmp_path):
    p = tmp_path / "latin1.json"
    p.write_bytes('{"friction": 1.0} # r\xe9glage'.encode("latin-1"))
    with pytest.raises(InputError, match=r"latin1\.json"):
        Scenario.load(p)


def test_not_an_object():
    with pytest.raises(InputError, match="object"):
        Scenario.from_dict([1.0])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("friction", 0.0),
        ("friction", -1.0),
        ("friction", 5.1),
        ("latency", 1.0),
        ("latency", -0.01),
        ("mass_scale", 10.0),
        ("mass_scale", 0.1),
        ("mass_jitter", 0.6),
        ("mass_jitter", -0.1),
        ("friction", float("nan")),
        ("latency", float("inf")),
        ("friction", "1.0"),
        ("mass_scale", None),
        ("latency", True),
    ],
)
def test_bad_value_names_the_field(field, value):
    with pytest.raises(InputError, match=f"scenario {field}\\b"):
        Scenario.from_dict({field: value})
    with pytest.raises(InputError, match=f"scenario {field}\\b"):
        Scenario(**{field: value})


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("friction", 0.05),
        ("friction", 5.0),
        ("latency", 0.5),
        ("mass_scale", 0.2),
        ("mass_scale", 5.0),
        ("mass_jitter", 0.5),
        ("latency", 0),
    ],
)
def test_range_ends_are_allowed(field, value):
    assert getattr(Scenario.from_dict({field: value}), field) == value


@pytest.mark.parametrize(
    "value",
    [
        [0.1],
        [0.1, 0.2, 0.3],
        [],
        ["a", 0.0],
        0.1,
        "ab",
        [float("nan"), 0.0],
        [2.0, 0.0],
        [True, False],  # JSON booleans are not numbers (the other fields reject them too)
    ],
)
def test_ball_offset_must_be_two_numbers(value):
    with pytest.raises(InputError, match="ball_offset"):
        Scenario.from_dict({"ball_offset": value})


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_bad_seed(seed):
    with pytest.raises(InputError, match="seed"):
        Scenario.from_dict({"seed": seed})


def test_mass_factors_are_reproducible():
    a = Scenario(mass_jitter=0.2, seed=5).link_mass_factors(LINKS)
    b = Scenario(mass_jitter=0.2, seed=5).link_mass_factors(LINKS)
    assert list(a) == LINKS
    assert a == b


def test_mass_factors_differ_between_seeds():
    a = Scenario(mass_jitter=0.2, seed=1).link_mass_factors(LINKS)
    b = Scenario(mass_jitter=0.2, seed=2).link_mass_factors(LINKS)
    assert all(a[n] != b[n] for n in LINKS)


def test_mass_factors_vary_between_links():
    f = Scenario(mass_jitter=0.2, seed=3).link_mass_factors(LINKS)
    assert len(set(f.values())) == len(LINKS)
    assert all(v > 0 for v in f.values())


@pytest.mark.parametrize("scale", [1.0, 1.3, 0.2])
def test_no_jitter_gives_mass_scale_everywhere(scale):
    for seed in (0, 9):
        f = Scenario(mass_scale=scale, seed=seed).link_mass_factors(LINKS)
        assert f == {n: pytest.approx(scale, abs=1e-15) for n in LINKS}


def test_jitter_spread_is_the_relative_deviation():
    names = [f"l{i}" for i in range(4000)]
    f = np.array(
        list(Scenario(mass_scale=2.0, mass_jitter=0.1, seed=4).link_mass_factors(names).values())
    )
    assert f.mean() == pytest.approx(2.0, abs=0.02)
    assert f.std() == pytest.approx(0.2, rel=0.1)


def test_a_friction_cone_is_kept_and_the_settings_own_leaves_the_stored_ids_alone():
    # "": the settings' cone; written only when it is another, so every episode id
    # stored before scenarios had a cone stays the same.
    assert "friction_cone" not in Scenario(friction=0.7).to_dict()
    assert (
        Scenario(friction=0.7).scenario_id()
        != Scenario(friction=0.7, friction_cone="elliptic").scenario_id()
    )
    s = Scenario(friction_cone="pyramidal")
    assert Scenario.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert s.cone("elliptic", "elliptic") == "pyramidal"
    assert Scenario().cone("default", "elliptic") == "elliptic"
    assert Scenario().cone("pyramidal", "elliptic") == "pyramidal"
    with pytest.raises(InputError, match=r"scenario friction_cone: 'cone'"):
        Scenario.from_dict({"friction_cone": "cone"})
