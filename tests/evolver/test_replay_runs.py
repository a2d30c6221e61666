"""Exact replays of whole runs in PyBullet, the engine whose resets once left something
behind: the same seed stores the same generations whatever the batches, and kill -9 plus
``--resume`` late in a run (a population of standers and kickers) ends as the
uninterrupted run ends."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from evolver.store import unpack_population

pytestmark = pytest.mark.world

BIN = Path(sys.executable).parent
RUN = """
[run]
population = 40
generations = 8
engine = "bullet"
seed = 11
[pool]
batch_size = {batch}
[gate]
threshold = 1e9          # no candidates: this is about evolution alone
validator_workers = 0
"""
STATS = "SELECT generation, best, mean, worst, best_genome FROM generations ORDER BY generation"
POPULATIONS = "SELECT generation, population FROM checkpoints ORDER BY generation"


def run_file(tmp_path: Path, batch: int) -> Path:
    path = tmp_path / f"run-{batch}.toml"
    path.write_text(RUN.format(batch=batch))
    return path


def evolver(db: Path, endpoint: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "dualsim-evolver"), "run", "--db", str(db), "-l", endpoint, *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def rows(db: Path, sql: str) -> list[tuple]:
    with sqlite3.connect(db) as con:
        return con.execute(sql).fetchall()


def finished(proc: subprocess.Popen) -> None:
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err[-3000:]


@pytest.mark.timeout(600)
@pytest.mark.slow
def test_one_seed_one_run_whatever_the_batches_and_a_late_kill_resumes_exactly(tmp_path, endpoint):
    """One item a batch against batches of three killed late and resumed: the same
    generations and populations (batches and a resume each would show a difference)."""
    whole = tmp_path / "whole.db"
    finished(
        evolver(whole, endpoint, "--run-file", str(run_file(tmp_path, 1)), "--local-workers", "2")
    )
    assert len(rows(whole, STATS)) == 8

    cut = tmp_path / "cut.db"
    proc = evolver(cut, endpoint, "--run-file", str(run_file(tmp_path, 3)), "--local-workers", "2")
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:  # kill inside generation 6, some of it stored
        try:
            done = rows(cut, "SELECT COUNT(*) FROM generations")[0][0]
            stored = rows(cut, "SELECT COUNT(*) FROM evaluations")[0][0]
        except sqlite3.OperationalError:
            continue
        if done == 6 and stored > rows(cut, "SELECT SUM(evaluations) FROM generations")[0][0]:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert rows(cut, "SELECT COUNT(*) FROM generations")[0][0] == 6, "meant to cut generation 6"
    fitness = np.frombuffer(
        rows(cut, "SELECT fitness FROM checkpoints WHERE generation = 5")[0][0], dtype="<f8"
    )
    assert (fitness >= 500).sum() >= 5 and (fitness > 550).sum() >= 2  # standers and kickers
    finished(evolver(cut, endpoint, "--resume", "--local-workers", "2"))
    assert rows(cut, STATS) == rows(whole, STATS)
    cut_pops = [(g, unpack_population(p).tolist()) for g, p in rows(cut, POPULATIONS)]
    whole_pops = [(g, unpack_population(p).tolist()) for g, p in rows(whole, POPULATIONS)]
    assert cut_pops == whole_pops
