"""dualsim-export, on real stores and against the real mock robot."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import qi
from small_store import small_store

from models.motion import genome
from models.motion.keyframes import Motion, sample_kick
from models.motion.timeline import Timeline
from models.robot.joints import JOINT_NAMES, STAND_INIT
from runtime.zenoh_cli import free_port

pytestmark = pytest.mark.world

BIN = Path(sys.executable).parent


def run(tool: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / tool), *args], capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture
def store_with_candidates(tmp_path) -> Path:
    return small_store(tmp_path / "r.db")


def test_export_json_is_the_timeline_sampled_for_angle_interpolation(store_with_candidates):
    proc = run(
        "dualsim-export",
        "--candidate",
        "c0002-abc",
        "--db",
        str(store_with_candidates),
        "--format",
        "json",
        "--speed",
        "0.5",
        "--episode",
        "2",
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert data["names"] == list(JOINT_NAMES)
    times = np.array(data["timeLists"][0])
    assert np.allclose(np.diff(times), 0.05) and times[0] == pytest.approx(0.05)
    assert times[-1] == pytest.approx(4.0)  # 2 s of motion at half speed
    motion = genome.decode(genome.encode(sample_kick()))
    d1 = motion.durations[0] / 0.5  # keyframe 1 is reached at d1 / speed
    i = round(d1 / 0.05) - 1
    angles = np.array(data["angleLists"])[:, i]
    np.testing.assert_allclose(angles, motion.keyframes[0], atol=1e-5)
    assert data["motion_hash"] == motion.content_hash()


def test_export_motion_round_trips_and_errors_are_clear(store_with_candidates, tmp_path):
    proc = run(
        "dualsim-export",
        "--candidate",
        "c0002-abc",
        "--db",
        str(store_with_candidates),
        "--format",
        "motion",
        "--out",
        str(tmp_path / "m.json"),
    )
    assert proc.returncode == 0
    assert Motion.load(tmp_path / "m.json") == genome.decode(genome.encode(sample_kick()))
    bad = run(
        "dualsim-export",
        "--candidate",
        "nobody",
        "--db",
        str(store_with_candidates),
        "--format",
        "json",
    )
    assert bad.returncode == 2 and "no candidate 'nobody'" in bad.stderr
    assert "Traceback" not in bad.stderr


@pytest.mark.slow
def test_an_exported_script_moves_the_mock_robot_through_the_motion(
    store_with_candidates, tmp_path
):
    url = f"tcp://127.0.0.1:{free_port()}"
    mock = subprocess.Popen(
        [str(BIN / "dualsim-mock-robot"), "--naoqi", url],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 60
        while True:  # the mock robot answers NAOqi calls once its world is loaded
            try:
                s = qi.Session()
                s.connect(url)
                s.service("ALMotion")
                s.close()
                break
            except RuntimeError:
                assert time.monotonic() < deadline, "the mock robot never came up"
                time.sleep(0.2)
        script = tmp_path / "kick.py"
        assert (
            run(
                "dualsim-export",
                "--candidate",
                "c0002-abc",
                "--db",
                str(store_with_candidates),
                "--format",
                "naoqi-py",
                "--speed",
                "1.0",
                "--episode",
                "3.2",
                "--out",
                str(script),
            ).returncode
            == 0
        )
        played = subprocess.run(
            [
                sys.executable,
                str(script),
                "--url",
                url,
                "--yes",
                "--record",
                str(tmp_path / "rec.json"),
            ],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
    finally:
        mock.terminate()
        mock.wait(20)
    assert played.returncode == 0, played.stderr[-2000:]
    assert "done: played 3.2 s" in played.stdout
    samples = json.loads((tmp_path / "rec.json").read_text())["samples"]
    measured = np.array([angles for _, angles in samples])
    motion = genome.decode(genome.encode(sample_kick()))
    commanded = Timeline(motion).sample(np.linspace(0, 3.2, 65))  # through the kick at 2.4 s
    reach = np.abs(commanded - STAND_INIT).max(axis=0)  # how far each joint is sent
    moved = np.abs(measured - STAND_INIT).max(axis=0)
    swinging = reach > 0.15
    assert swinging.sum() >= 3
    assert (moved[swinging] > 0.5 * reach[swinging]).all()  # the robot went where it was sent
