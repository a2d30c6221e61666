"""dualsim-lab report --out on a real store: figures, gate tables and candidate sheets."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from small_store import small_store

pytestmark = pytest.mark.world


def run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "lab.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


@pytest.fixture
def store_with_candidates(tmp_path) -> Path:
    return small_store(tmp_path / "r.db")


def test_report_writes_readable_figures_and_tables_whose_counts_are_the_stores(
    store_with_candidates, tmp_path
):
    out = tmp_path / "report"
    proc = run("report", "--db", str(store_with_candidates), "--out", str(out))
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
