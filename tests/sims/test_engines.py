"""The contract every engine passes (after dm_control's suite test): same body, same
start, same friction, same limits; stands, falls, deterministic, resets like new."""

from __future__ import annotations

import numpy as np
import pytest

from models.errors import InputError
from models.motion import genome
from models.motion.keyframes import Motion, sample_kick
from models.motion.speed import Playback
from models.robot.body import FOOT_HEIGHT, Contacts
from models.robot.joints import (
    JOINT_NAMES,
    L_HIP_YAW_PITCH,
    LOWER,
    R_HIP_YAW_PITCH,
    STAND_INIT,
    UPPER,
    posture,
)
from models.task.path import SAMPLES, disagreement, min_margin
from models.task.scenario import Scenario
from models.task.settings import default_settings
from models.vocab import ENGINES
from sims.engines.bullet_engine import BulletEngine
from sims.engines.mujoco_engine import MujocoEngine
from sims.task.actuation import reference
from sims.task.evaluator import make_engine
from sims.task.kick import run_episode

#: The published link masses (nao-facts.json, total of the 25 links).
NAO_MASS = 5.30535
#: HipOffsetZ + ThighLength + TibiaLength + FootHeight (Aldebaran doc, mm).
ZERO_POSE_TORSO_TO_SOLE = (85.0 + 100.0 + 102.9 + 45.19) / 1000
J = {n: i for i, n in enumerate(JOINT_NAMES)}


def held(q: np.ndarray) -> Motion:
    return Motion(np.tile(q, (4, 1)), np.ones(4))


def pose_with(**angles: float) -> np.ndarray:
    q = STAND_INIT.copy()
    for name, value in angles.items():
        q[J[name]] = value
    return q


def test_stand_init_is_held_for_5_s_and_scores_500(engine):
    ep = run_episode(engine, held(STAND_INIT), Scenario())
    assert not ep.fell, ep.fall_cause
    assert ep.upright_time == pytest.approx(5.0)
    assert abs(ep.ball_dx) < 1e-3
    assert ep.fitness == pytest.approx(500.0, abs=0.1)
    assert ep.steps == round(5.0 / engine.settings.timestep)
    assert engine.ground_contacts() == {"l_ankle", "r_ankle"}
    np.testing.assert_allclose(engine.joint_angles(), STAND_INIT, atol=0.05)


#: Jack-knife forward: hips flexed hard, knees straight, ankles tipped forward.
TOPPLE = held(
    pose_with(
        LHipPitch=-1.5,
        RHipPitch=-1.5,
        LKneePitch=0.0,
        RKneePitch=0.0,
        LAnklePitch=0.9,
        RAnklePitch=0.9,
    )
)


def test_a_toppling_motion_falls_early_and_the_same_way_each_time(engine):
    topple = TOPPLE
    first = run_episode(engine, topple, Scenario())
    again = run_episode(engine, topple, Scenario())
    assert first.fell
    assert 0.2 < first.upright_time < 3.0
    assert first.fitness == pytest.approx(100 * first.upright_time, rel=0.2)
    assert (again.upright_time, again.fall_cause) == (first.upright_time, first.fall_cause)


@pytest.mark.world
def test_both_engines_see_the_topple_fall_at_about_the_same_time():
    engines = [make_engine(e) for e in ENGINES]
    try:
        times = [run_episode(e, TOPPLE, Scenario()).upright_time for e in engines]
    finally:
        for e in engines:
            e.close()
    assert abs(times[0] - times[1]) < 0.5


def test_total_mass_is_the_published_one_and_scales(engine):
    engine.reset(Scenario())
    assert sum(engine.link_masses().values()) == pytest.approx(NAO_MASS, abs=1e-6)
    engine.reset(Scenario(mass_scale=1.2))
    assert sum(engine.link_masses().values()) == pytest.approx(1.2 * NAO_MASS, abs=1e-6)
    engine.reset(Scenario(mass_jitter=0.1, seed=4))
    jittered = engine.link_masses()
    assert jittered != pytest.approx(make_engine(engine.name).link_masses())
    engine.reset(Scenario())
    assert sum(engine.link_masses().values()) == pytest.approx(NAO_MASS, abs=1e-6)


@pytest.mark.world
@pytest.mark.parametrize("kind", [BulletEngine, MujocoEngine])
def test_zero_pose_torso_stands_at_the_documented_height(kind):
    zero = posture("StandZero")
    eng = kind(start_q=zero)
    try:
        eng.reset(Scenario())
        assert eng.torso_position()[2] == pytest.approx(ZERO_POSE_TORSO_TO_SOLE, abs=1e-4)
        for _ in range(50):  # half a second on the ground
            eng.control(zero)
        assert eng.torso_position()[2] == pytest.approx(ZERO_POSE_TORSO_TO_SOLE, abs=2e-3)
        # Upright within the servos' give under gravity (a few tenths of a degree per joint).
        np.testing.assert_allclose(eng.torso_rotation(), np.eye(3), atol=0.05)
        assert eng.ground_contacts() == {"l_ankle", "r_ankle"}
    finally:
        eng.close()


@pytest.mark.world
def test_both_engines_start_in_the_same_pose_to_a_millimetre():
    a, b = engines = [make_engine(e) for e in ENGINES]
    try:
        for e in engines:
            e.reset(Scenario())
        np.testing.assert_allclose(a.torso_position(), b.torso_position(), atol=1e-3)
        np.testing.assert_allclose(a.torso_rotation(), b.torso_rotation(), atol=1e-4)
        np.testing.assert_allclose(a.ball_position(), b.ball_position(), atol=1e-3)
        np.testing.assert_allclose(a.joint_angles(), b.joint_angles(), atol=1e-9)
        np.testing.assert_allclose(a.joint_angles(), STAND_INIT, atol=1e-9)
        assert a.torso_position()[2] > FOOT_HEIGHT
    finally:
        for e in engines:
            e.close()


def test_joint_limits_are_the_published_radians(engine):
    lower, upper = engine.joint_limits()
    np.testing.assert_allclose(lower, LOWER, atol=1e-6)
    np.testing.assert_allclose(upper, UPPER, atol=1e-6)
    # LKneePitch bends to 121 degrees, not 121 radians or 2.1 degrees.
    assert np.degrees(upper[J["LKneePitch"]]) == pytest.approx(121.04, abs=0.01)


@pytest.mark.parametrize("factor", [1.0, 0.6])
def test_friction_in_effect_is_the_specified_one(engine, factor):
    engine.reset(Scenario(friction=factor))
    want = Contacts().scaled(factor)
    got = engine.effective_friction()
    assert got.robot_ground == pytest.approx(want.robot_ground)
    assert got.ball_ground == pytest.approx(want.ball_ground)
    assert got.ball_rolling == pytest.approx(want.ball_rolling)
    assert got.ball_robot == pytest.approx(want.ball_robot)
    engine.reset(Scenario())


def test_right_hip_yaw_pitch_follows_the_left(engine):
    q = pose_with(LHipYawPitch=-0.3, RHipYawPitch=-0.3)
    motion = Motion(np.vstack([q, STAND_INIT, q, q]), np.array([0.6, 0.6, 0.6, 0.6]))
    targets = reference(motion, engine.settings, Scenario())
    engine.reset(Scenario())
    worst = 0.0
    for row in targets[:200]:
        engine.control(row)
        a = engine.joint_angles()
        worst = max(worst, abs(a[L_HIP_YAW_PITCH] - a[R_HIP_YAW_PITCH]))
    assert worst < 0.03
    assert engine.joint_angles()[L_HIP_YAW_PITCH] == pytest.approx(-0.3, abs=0.03)


def test_ball_offset_moves_the_ball_start(engine):
    engine.reset(Scenario())
    home = engine.ball_position()
    engine.reset(Scenario(ball_offset=(0.02, -0.01)))
    np.testing.assert_allclose(engine.ball_position() - home, [0.02, -0.01, 0.0], atol=1e-9)
    engine.reset(Scenario())


def _same(a, b) -> bool:
    x, y = a.to_dict(), b.to_dict()
    x.pop("wall_s")
    y.pop("wall_s")
    return x == y


def test_reset_gives_exactly_what_a_fresh_load_gives(engine):
    rng = np.random.default_rng(7)
    motions = [genome.decode(rng.integers(0, 2, genome.N_BITS)) for _ in range(3)]
    scenario = Scenario(
        friction=0.8,
        mass_scale=1.1,
        mass_jitter=0.05,
        ball_offset=(0.01, 0.0),
        latency=0.02,
        seed=3,
    )
    # Leave some state behind, the other friction cone among it.
    run_episode(engine, sample_kick(), Scenario(friction=1.3, friction_cone="pyramidal"))
    reused = [run_episode(engine, m, scenario) for m in motions]
    fresh_engine = make_engine(engine.name, default_settings(engine.name))
    try:
        fresh = [run_episode(fresh_engine, m, scenario) for m in motions]
    finally:
        fresh_engine.close()
    assert all(_same(a, b) for a, b in zip(reused, fresh, strict=True))


@pytest.mark.parametrize("cone", ["pyramidal", "elliptic"])
def test_a_scenarios_friction_cone_plays_as_settings_of_that_cone_do(engine, cone):
    own = make_engine(engine.name, engine.settings.with_(friction_cone=cone))
    try:
        expected = run_episode(own, sample_kick(), Scenario())
    finally:
        own.close()
    assert _same(run_episode(engine, sample_kick(), Scenario(friction_cone=cone)), expected)


def test_the_two_friction_cones_play_the_sample_kick_differently(engine):
    pyramid, cone = (
        run_episode(engine, sample_kick(), Scenario(friction_cone=c))
        for c in ("pyramidal", "elliptic")
    )
    assert pyramid.fitness != cone.fitness


def test_the_sample_kick_stays_up_and_moves_the_ball_forward(engine):
    ep = run_episode(engine, sample_kick(), Scenario())
    assert not ep.fell, ep.fall_cause
    assert ep.ball_dx > 0.3
    assert ep.fitness > 500 * (1 + 0.3)


def test_latency_delays_the_motion(engine):
    q = pose_with(LShoulderPitch=0.0)
    motion = Motion(np.tile(q, (4, 1)), np.array([0.5, 0.5, 0.5, 0.5]))
    settings = engine.settings
    prompt = reference(motion, settings, Scenario())
    late = reference(motion, settings, Scenario(latency=0.1))
    np.testing.assert_allclose(late[10:], prompt[:-10], atol=1e-12)
    np.testing.assert_allclose(late[:10], np.tile(STAND_INIT, (10, 1)), atol=1e-12)


@pytest.mark.parametrize("name", ENGINES)
def test_a_time_step_the_servo_cannot_be_stable_at_is_refused_by_name(name):
    with pytest.raises(InputError, match=r"servo of LWristYaw, RWristYaw would not be stable"):
        make_engine(name, default_settings(name).with_(timestep=0.01))


@pytest.mark.parametrize("stiffness", [5e4, 2e5])
def test_a_sprung_floor_sinks_the_robot_as_far_as_its_spring_would(engine, stiffness):
    """A floor given in N/m: both engines rest the standing robot about as deep as that
    spring would hold its weight (each realises it its own way)."""
    run_episode(engine, held(STAND_INIT), Scenario())
    hard = engine.torso_position()[2]
    run_episode(engine, held(STAND_INIT), Scenario(floor_stiffness=stiffness))
    sink = hard - engine.torso_position()[2]
    assert sink == pytest.approx(NAO_MASS * 9.81 / stiffness, rel=0.3)
    run_episode(engine, held(STAND_INIT), Scenario())  # and the stiff floor is back
    assert engine.torso_position()[2] == pytest.approx(hard, abs=1e-5)


def test_a_tilted_floor_tilts_gravity_and_a_weaker_servo_sags_more(engine):
    ep = run_episode(engine, held(STAND_INIT), Scenario(floor_tilt=5.0, floor_tilt_dir=90.0))
    assert not ep.fell
    g = np.array(Scenario(floor_tilt=5.0, floor_tilt_dir=90.0).gravity())
    assert np.degrees(np.arccos(-g[2] / np.linalg.norm(g))) == pytest.approx(5.0)
    knees = [J["LKneePitch"], J["RKneePitch"]]
    run_episode(engine, held(STAND_INIT), Scenario())
    stiff = np.abs(engine.joint_angles()[knees] - STAND_INIT[knees]).max()
    run_episode(engine, held(STAND_INIT), Scenario(stiffness_scale=0.3))
    soft = np.abs(engine.joint_angles()[knees] - STAND_INIT[knees]).max()
    assert soft > 2 * stiff  # the knees carry the weight: a softer P servo holds them lower


@pytest.mark.world
def test_centre_of_mass_offsets_move_mujoco_links_and_pybullet_refuses_them():
    shifted = Scenario(com_jitter=0.005, seed=3)
    with make_engine("mujoco") as mj:
        run_episode(mj, held(STAND_INIT), Scenario())
        plain = mj.com_position()
        run_episode(mj, held(STAND_INIT), shifted)
        assert np.linalg.norm(mj.com_position() - plain) > 5e-4
    with make_engine("bullet") as pb, pytest.raises(InputError, match="centre of mass"):
        pb.reset(shifted)


def test_standing_through_a_slowed_motion_and_its_settle_still_scores_500(engine):
    """At 0.25 the whole 5 s of motion plays over 20 s, then 1 s held: t is all of T."""
    ep = run_episode(engine, held(STAND_INIT), Scenario(), Playback(5.0, 0.25, 1.0))
    assert not ep.fell, ep.fall_cause
    assert ep.upright_time == pytest.approx(21.0) and ep.speed == 0.25
    assert ep.motion_time == pytest.approx(5.0) and ep.fitness == pytest.approx(500.0, abs=0.1)
    fall = run_episode(engine, TOPPLE, Scenario(), Playback(5.0, 0.25, 1.0))
    assert fall.fell and fall.motion_time == pytest.approx(5.0 * fall.upright_time / 21.0)


def test_the_path_follows_the_centre_of_mass_out_of_the_support_in_a_topple(engine):
    stand = run_episode(engine, held(STAND_INIT), Scenario())
    topple = run_episode(engine, TOPPLE, Scenario())
    assert len(stand.path) == SAMPLES
    # Standing: the centre of mass between the feet, several cm from the support's edge.
    assert 0.04 < min_margin(stand.path) <= max(s[3] for s in stand.path) < 0.10
    # Toppling (it sits down backwards onto a thigh): the path stops at the fall, after the
    # centre of mass has moved back and left the feet (negative margin).
    assert len(topple.path) < SAMPLES
    assert topple.path[-1][1] < stand.path[-1][1] - 0.05
    assert min_margin(topple.path) < -0.02


@pytest.mark.world
def test_standing_both_engines_agree_on_the_path():
    engines = [make_engine(e) for e in ENGINES]
    try:
        paths = [run_episode(e, held(STAND_INIT), Scenario()).path for e in engines]
    finally:
        for e in engines:
            e.close()
    com, tilt = disagreement(*paths)
    assert com < 0.005 and tilt < 1.0
