"""The benchmarks run as ``make bench`` runs them, on a small mix: they print the ratios
they promise, measured in the same run."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

pytestmark = pytest.mark.world


def run(*args: str) -> str:
    """``dualsim-lab ARGS`` (as a module: the worktree's code, whatever is installed)."""
    proc = subprocess.run(
        [sys.executable, "-m", "lab.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_the_evaluator_benchmark_prints_its_overhead_and_the_reset_cost():
    out = run("bench", "evaluators", "--random", "2", "--repeats", "1")
    for engine in ("bullet", "mujoco"):
        line = re.search(
            rf"^{engine} .*overhead ([+-][\d.]+)%.*\n\s+exact reset ([\d.]+) ms", out, re.M
        )
        assert line, out
        assert -50 < float(line.group(1)) < 100 and float(line.group(2)) > 0


def test_the_agreement_battery_prints_a_row_per_motion_and_speed(tmp_path):
    none = tmp_path / "none.json"
    out = run("bench", "agreement", "--speed", "1", "--evolved", str(none))
    for motion in ("StandInit held", "slow squat", "one leg, held", "sample kick"):
        assert re.search(rf"^{motion}\s+1\.00\s+-/-", out, re.M), out
    assert "reference at 1.00: falls agree 4/4" in out
