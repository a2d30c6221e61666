"""The generated URDF and MJCF: loadable by the engines and faithful to the facts."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from models.robot.actuators import servo_model
from models.robot.body import World
from models.robot.joints import JOINT_NAMES, LOWER, STAND_INIT, UPPER
from models.robot.mjcf import mjcf
from models.robot.urdf import world_urdfs
from models.task.settings import default_settings
from tools.model_files import main as model_main


@pytest.mark.world
def test_mjcf_reads_angles_as_radians_and_keeps_the_joint_order():
    world = World()
    text = mjcf(world, world.start_pose())
    assert ET.fromstring(text).find("compiler").get("angle") == "radian"
    model = mujoco.MjModel.from_xml_string(text)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt)]
    assert names == ["root", *JOINT_NAMES, "ball"]
    np.testing.assert_allclose(model.jnt_range[1:-1, 0], LOWER, atol=1e-7)
    np.testing.assert_allclose(model.jnt_range[1:-1, 1], UPPER, atol=1e-7)
    # The servo law is ours: the actuators pass its torque on as they are, and the joints
    # carry its reflected rotor inertia and no damping of MuJoCo's own.
    assert (model.actuator_gear[:, 0] == 1).all() and not model.actuator_ctrllimited.any()
    servo = servo_model(default_settings("mujoco").servo)
    np.testing.assert_allclose(model.dof_armature[6:30], servo.armature, rtol=1e-6)
    assert (model.dof_damping == 0).all()
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "start")
    np.testing.assert_allclose(model.key_qpos[key, 7:31], STAND_INIT, atol=1e-7)


def test_urdf_parts_hold_the_robot_ball_and_ground():
    parts = {name: ET.fromstring(text) for name, text in world_urdfs(World()).items()}
    robot = parts["robot"]
    joints = {j.get("name"): j for j in robot.findall("joint")}
    assert sorted(joints) == sorted(JOINT_NAMES)
    knee = joints["RKneePitch"].find("limit")
    assert float(knee.get("upper")) == pytest.approx(np.radians(121.47), abs=1e-4)
    masses = [float(link.find("inertial/mass").get("value")) for link in robot.findall("link")]
    assert sum(masses) == pytest.approx(5.30535, abs=1e-6)
    assert all(m > 0 for m in masses)  # PyBullet gives a link without an inertial 1 kg
    ball = parts["ball"].find("link")
    assert float(ball.find("collision/geometry/sphere").get("radius")) == pytest.approx(0.05)
    assert float(ball.find("inertial/mass").get("value")) == pytest.approx(0.045)
    assert parts["ground"].find("link/contact/lateral_friction").get("value") == "1"


@pytest.mark.world
@pytest.mark.parametrize(("fmt", "part"), [("mjcf", None), ("urdf", "robot"), ("urdf", "ball")])
def test_dualsim_model_writes_a_file_the_engine_loads(tmp_path, fmt, part, capsys):
    out = tmp_path / f"world.{fmt}"
    argv = ["--format", fmt, "--out", str(out)] + (["--part", part] if part else [])
    assert model_main(argv) == 0
    if fmt == "mjcf":
        model = mujoco.MjModel.from_xml_path(str(out))
        assert model.nu == len(JOINT_NAMES)
    else:
        import pybullet

        cid = pybullet.connect(pybullet.DIRECT)
        try:
            body = pybullet.loadURDF(str(out), physicsClientId=cid)
            expected = len(JOINT_NAMES) if part == "robot" else 0
            assert pybullet.getNumJoints(body, physicsClientId=cid) == expected
        finally:
            pybullet.disconnect(cid)


def test_dualsim_model_reports_an_unwritable_path(tmp_path, capsys):
    assert model_main(["--format", "mjcf", "--out", str(tmp_path / "no" / "such" / "x.xml")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("dualsim-model: error: cannot write")
    assert "Traceback" not in err
