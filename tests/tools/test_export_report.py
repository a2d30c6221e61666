"""dualsim-report --out and dualsim-export, on real stores and against the real mock robot."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import qi

from evolver.gate.tables import GateStore, StudyRow
from evolver.store import RunStore
from models.gate.speeds import SpeedVerdict
from models.motion import genome
from models.motion.keyframes import Motion, sample_kick
from models.motion.timeline import Timeline
from models.robot.joints import JOINT_NAMES, STAND_INIT
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.vocab import Verdict
from models.wire.telemetry import GenerationStats
from runtime.zenoh_cli import free_port

pytestmark = pytest.mark.world

BIN = Path(sys.executable).parent


def run(tool: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / tool), *args], capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture
def store_with_candidates(tmp_path) -> Path:
    """A small real store: three generations and two candidates, one with trials, a study
    episode and an execution."""
    db = tmp_path / "r.db"
    config = RunConfig(population=4, generations=3)
    kick = genome.to_hex(genome.encode(sample_kick()))
    with RunStore(db) as store:
        settings = config.sim_settings()
        store.create_run(
            "r1",
            config.to_file_dict(),
            config.config_id(),
            settings.to_dict(),
            settings.settings_id(),
        )
        pop = np.zeros((4, genome.N_BITS), dtype=np.uint8)
        store.save_checkpoint(0, pop, {"state": 1})
        for g in range(3):
            stats = GenerationStats(
                generation=g,
                best=600.0 + 100 * g,
                mean=400.0 + 50 * g,
                worst=100.0,
                best_genome=kick,
                evaluations=4,
                cached=0,
                wall_s=1.0,
                workers=2,
            )
            store.finish_generation(stats, np.full(4, 500.0), pop, {"state": g + 2})
        gates = GateStore(store)
        motion = genome.decode(genome.from_hex(kick))
        gates.add("c0002-abc", kick, motion.content_hash(), 2, 800.0)
        gates.add("c0001-def", "0" * 104, "x" * 64, 1, 700.0)
        ep = Episode("mujoco", 750.0, 5.0, False, "", 0.3, 0.0, 12.0, 2500, 0.1)
        gates.transition("c0002-abc", "validating", "test", "test")
        gates.put_trials("c0002-abc", 0, 0.25, "mujoco", [({"friction": 1.0}, ep)] * 3)
        gates.put_speed("c0002-abc", SpeedVerdict(0.25, Verdict.VALIDATED, "no falls", 750.0, 0.5))
        gates.transition("c0002-abc", "validated", "no falls", "test", verdict="validated")
        gates.put_study([StudyRow("c0002-abc", "reality-bullet", 0.25, 0, ep)])
        gates.transition("c0002-abc", "approved", "test", "operator")
        gates.transition("c0002-abc", "executing", "test", "bridge")
        gates.put_execution(
            "x1",
            "c0002-abc",
            "mocky",
            "mock",
            0.25,
            "transferred",
            {"rms_error": 0.0312, "max_error": 0.12, "max_tilt_deg": 9.0},
        )
        gates.transition("c0002-abc", "transferred", "test", "bridge")
    return db


def test_report_writes_readable_figures_and_tables_whose_counts_are_the_stores(
    store_with_candidates, tmp_path
):
    out = tmp_path / "report"
    proc = run("dualsim-report", "--db", str(store_with_candidates), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    for name in ("fitness.png", "restriction.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000  # a drawn figure, not empty
    gate = (out / "gate.md").read_text()
    assert "| validated | 1 |" in gate and "| not yet judged | 1 |" in gate
    assert "| reality-bullet | 0.25 | validated | 1 | 0 | 0 |" in gate  # the study's row
    assert "| all | 0.25 | 1/1 (100%) [21%, 100%] | 0/0 | - |" in gate  # Wilson's interval
    assert gate.count("| validated | 1 | 0 | 0 | 1/1 (100%) |") == 1  # the mock robot's row
    assert proc.stdout.strip() in gate  # the same table on stdout
    sheet = (out / "candidates" / "c0002-abc.md").read_text()
    assert (
        sheet.count("| mujoco (stage 1) at 0.25 |") == 3 and "| reality-bullet at 0.25 |" in sheet
    )
    assert "| x1 | mocky (mock) | 0.25 | transferred | 0.0312 |" in sheet
    summary = json.loads((out / "summary.json").read_text())
    assert [g["best"] for g in summary["generations"]] == [600.0, 700.0, 800.0]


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
        "--seconds",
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
        [str(BIN / "dualsim-mock-robot"), "--listen", url],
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
                "--seconds",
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
