"""The benchmarks run as ``make bench`` runs them, on a small mix: they print the ratios
they promise, measured in the same run."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.world

BIN = Path(sys.executable).parent


def run(tool: str, *args: str) -> str:
    proc = subprocess.run(
        [str(BIN / tool), *args], capture_output=True, text=True, timeout=600, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_the_evaluator_benchmark_prints_its_overhead_and_the_reset_cost():
    out = run("dualsim-bench", "--random", "2", "--repeats", "1")
    for engine in ("bullet", "mujoco"):
        line = re.search(
            rf"^{engine} .*overhead ([+-][\d.]+)%.*\n\s+exact reset ([\d.]+) ms", out, re.M
        )
        assert line, out
        assert -50 < float(line.group(1)) < 100 and float(line.group(2)) > 0


def test_the_agreement_battery_prints_a_row_per_motion_and_speed(tmp_path):
    none = tmp_path / "none.json"
    out = run("dualsim-bench-agreement", "--speeds", "1", "--evolved", str(none))
    for motion in ("StandInit held", "slow squat", "one leg, held", "sample kick"):
        assert re.search(rf"^{motion}\s+1\.00\s+-/-", out, re.M), out
    assert "reference at 1.00: falls agree 4/4" in out
