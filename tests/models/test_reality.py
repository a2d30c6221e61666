"""Reality files: the shipped fleet, a user's own file, and every wrong key refused by the
name the user wrote."""

from __future__ import annotations

from pathlib import Path

import pytest

from models.errors import InputError
from models.task.reality import DEFAULT, FORMAT, Reality, fleet, reality, shipped

UNSEEN = Path(__file__).parents[1] / "data" / "unseen-realities"
MINIMAL = {"format": FORMAT, "name": "mine", "engine": "mujoco"}


def test_the_fleet_covers_both_engine_families_and_differs_in_structure():
    realities = fleet()
    assert len(realities) >= 8
    assert {r.engine for r in realities} == {"bullet", "mujoco"}
    assert DEFAULT in {r.name for r in realities}
    assert [r.name for r in realities] == list(shipped())  # named as their files
    for r in realities:
        assert r.description, r.name
        # finer physics than the evaluators', the other friction cone
        assert r.settings.timestep < 0.005 and r.settings.friction_cone == "pyramidal", r.name
    servos = {(r.settings.servo.stiffness_scale, r.settings.servo.backlash) for r in realities}
    floors = {(r.scenario.floor_stiffness, r.scenario.floor_tilt) for r in realities}
    assert len(servos) >= 4 and len(floors) >= 3


def test_a_file_by_path_and_a_shipped_one_by_name(tmp_path):
    own = tmp_path / "my-nao.toml"
    own.write_text(
        f'format = "{FORMAT}"\nname = "my-nao"\nengine = "bullet"\nseed = 4\n'
        "[servo]\nstiffness_scale = 0.7\nlatency = 0.02\n[contacts]\nrobot_ground = 0.6\n"
        "stiffness = 3e5\ndamping = 2e3\n[floor]\ntilt = 0.5\n[sensors]\nimu_noise = 0.01\n"
    )
    mine = reality(own)
    assert (mine.name, mine.engine, mine.imu_noise) == ("my-nao", "bullet", 0.01)
    assert mine.settings.servo.stiffness_scale == 0.7
    assert mine.settings.contacts.robot_ground == 0.6
    assert (mine.scenario.latency, mine.scenario.floor_stiffness) == (0.02, 3e5)
    assert mine.scenario.floor_tilt == 0.5 and mine.scenario.seed == 4
    assert mine.with_seed(9).scenario.seed == 9 and mine.with_seed(9).name == "my-nao"
    assert reality("soft-foam-mat").name == "soft-foam-mat"


def test_the_held_out_realities_load_and_are_not_in_the_fleet():
    files = sorted(UNSEEN.glob("*.toml"))
    assert len(files) >= 5
    held_out = [Reality.load(f) for f in files]
    assert {r.engine for r in held_out} == {"bullet", "mujoco"}
    assert not {r.name for r in held_out} & set(shipped())
    assert [r.name for r in held_out] == [f.stem for f in files]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"format": "dualsim.reality/2"}, "format: must be 'dualsim.reality/1'"),
        ({"engine": "ode"}, "engine: 'ode' is not one of bullet, mujoco"),
        ({"colour": "red"}, "colour: unknown key"),
        ({"sensor": {"imu_noise": 0.1}}, "sensor: unknown key"),
        ({"servo": {"stifness_scale": 1.0}}, "servo.stifness_scale: unknown key"),
        ({"servo": {"stiffness_scale": "soft"}}, "servo.stiffness_scale: must be a number"),
        ({"servo": {"stiffness_scale": -1.0}}, "servo.stiffness_scale: -1.0 is outside"),
        ({"contacts": {"robot_ground": -0.5}}, "contacts.robot_ground: -0.5 is outside"),
        ({"contacts": {"stiffness": 10.0}}, "contacts.stiffness: 10 N/m would sink"),
        ({"floor": {"tilt": 30.0}}, "floor.tilt: 30.0 is outside"),
        ({"mass": {"scale": 0.0}}, "mass.scale: 0.0 is outside"),
        ({"physics": {"friction_cone": "round"}}, "physics.friction_cone: 'round' is not"),
        ({"sensors": {"joint_noise": 2.0}}, "sensors.joint_noise: 2.0 is outside"),
        ({"servo": 1}, "servo: must be a table"),
        ({"engine": "bullet", "mass": {"com_jitter": 0.01}}, "mass.com_jitter: a PyBullet"),
    ],
)
def test_a_wrong_key_is_refused_by_its_dotted_name(change, message):
    with pytest.raises(InputError, match="^" + message.replace("(", r"\(").replace(".", r"\.")):
        Reality.from_dict(MINIMAL | change)


def test_missing_and_unreadable_files_say_so(tmp_path):
    with pytest.raises(InputError, match="no reality 'nope': give a file, or one of"):
        reality("nope")
    with pytest.raises(InputError, match="cannot read"):
        reality(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("format = ")
    with pytest.raises(InputError, match="bad.toml: not TOML"):
        reality(bad)
    nameless = tmp_path / "nameless.toml"
    nameless.write_text(f'format = "{FORMAT}"\nengine = "mujoco"\n')
    with pytest.raises(InputError, match="nameless.toml: name: missing"):
        reality(nameless)
