"""The command-line tools as a user runs them: real processes, real exit codes."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from models.motion.keyframes import sample_kick

pytestmark = pytest.mark.world

BIN = Path(sys.executable).parent


def run(tool: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / tool), *args], capture_output=True, text=True, timeout=120, check=False
    )


def test_eval_json_is_one_clean_object_on_stdout(tmp_path):
    path = tmp_path / "kick.json"
    sample_kick().save(path)
    for engine in ("bullet", "mujoco"):
        proc = run("dualsim-eval", "--engine", engine, "--motion", str(path), "--json")
        assert proc.returncode == 0, proc.stderr
        episode = json.loads(proc.stdout)  # nothing else on stdout, not even PyBullet's banner
        assert episode["engine"] == engine
        for key in (
            "fitness",
            "upright_time",
            "fell",
            "ball_dx",
            "ball_dy",
            "max_tilt",
            "steps",
            "wall_s",
        ):
            assert key in episode
        assert episode["fitness"] > 500
        assert math.isclose(
            episode["fitness"], (1 + max(episode["ball_dx"], 0)) * 100 * episode["upright_time"]
        )


def test_eval_prints_a_table_for_a_genome():
    proc = run("dualsim-eval", "--engine", "mujoco", "--genome", "7" * 104)
    assert proc.returncode == 0, proc.stderr
    assert "fitness" in proc.stdout and "upright" in proc.stdout


def _motion_file(tmp_path: Path, mutate) -> str:
    data = sample_kick().to_dict()
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    return str(path)


def _drop_joint(d):
    i = d["joints"].index("LKneePitch")
    del d["joints"][i]
    for row in d["keyframes"]:
        del row[i]


def _nan(d):
    d["keyframes"][2][d["joints"].index("RAnkleRoll")] = float("nan")


def _too_far(d):
    d["keyframes"][1][d["joints"].index("LKneePitch")] = 3.0


def _tag(d):
    d["format"] = "dualsim.motion/2"


BAD_MOTIONS = {
    "missing joint": (_drop_joint, "missing LKneePitch"),
    "NaN": (_nan, "keyframe 3, joint RAnkleRoll"),
    "outside limits": (_too_far, "keyframe 2, joint LKneePitch"),
    "format tag": (_tag, "format must be 'dualsim.motion/1'"),
}


@pytest.mark.parametrize("case", sorted(BAD_MOTIONS))
def test_eval_refuses_a_bad_motion_with_one_clear_line(tmp_path, case):
    mutate, expected = BAD_MOTIONS[case]
    proc = run("dualsim-eval", "--engine", "mujoco", "--motion", _motion_file(tmp_path, mutate))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualsim-eval: error: ")
    assert expected in lines[0]


@pytest.mark.parametrize(
    ("genome", "expected"),
    [
        ("0" * 103, "104 digits, got 103"),
        ("0" * 105, "104 digits, got 105"),
        ("g" + "0" * 103, "non-hex character 'g'"),
    ],
)
def test_eval_refuses_a_bad_genome(genome, expected):
    proc = run("dualsim-eval", "--engine", "mujoco", "--genome", genome)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dualsim-eval: error: genome hex ")
    assert expected in lines[0]


def test_eval_refuses_missing_files_and_bad_scenarios(tmp_path):
    proc = run("dualsim-eval", "--motion", str(tmp_path / "nope.json"))
    assert proc.returncode == 2 and "cannot read" in proc.stderr and "Traceback" not in proc.stderr
    scenario = tmp_path / "s.json"
    scenario.write_text(json.dumps({"friction": 0.9, "gravity": 3}))
    proc = run("dualsim-eval", "--genome", "7" * 104, "--scenario", str(scenario))
    assert proc.returncode == 2 and "unknown key 'gravity'" in proc.stderr


def test_demo_shows_both_engines_side_by_side():
    proc = run("dualsim-demo")
    assert proc.returncode == 0, proc.stderr
    header = proc.stdout.splitlines()[1].split()
    assert header == ["bullet", "mujoco"]
    fitness = [float(v) for v in proc.stdout.splitlines()[2].split()[1:]]
    assert len(fitness) == 2 and all(f > 500 for f in fitness)
    # The kick stands on one foot: each engine's closest approach to tipping is below the
    # ~7 cm of standing on both, and the two paths are compared.
    support = next(line for line in proc.stdout.splitlines() if line.startswith("min support"))
    assert all(float(v) < 5.0 for v in support.split()[-2:])
    assert re.search(r"their paths apart: centre of mass \d+\.\d cm, tilt \d+\.\d deg", proc.stdout)


@pytest.mark.parametrize("args", [["--demo"], []])
def test_the_console_without_a_terminal_says_so_and_exits_at_once(tmp_path, args):
    """Under a pipe (cron, CI, ``make demo | tee``) Textual would spin forever."""
    folder = tmp_path / "demo"
    extra = ["--demo-dir", str(folder)] if args else []
    proc = subprocess.run(
        [str(BIN / "dualsim-tui"), *args, *extra],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert proc.returncode == 2
    assert "needs a terminal" in proc.stderr and "Traceback" not in proc.stderr
    assert not folder.exists()  # nothing was started


def test_a_reader_that_stops_early_ends_a_command_without_a_traceback():
    # Every command's body runs in run_command; `| head` closes the pipe mid-output.
    body = "lambda: [print('candidate ' * 20) for _ in range(200_000)] and 0"
    script = f"import sys; from runtime.cli import run_command; sys.exit(run_command('x', {body}))"
    writer = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert writer.stdout is not None and writer.stderr is not None
    assert writer.stdout.readline().startswith(b"candidate")
    writer.stdout.close()
    assert writer.wait(timeout=60) == 141
    assert writer.stderr.read() == b""
