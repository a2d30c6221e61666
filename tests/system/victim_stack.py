"""Not collected on its own (no ``test_`` prefix): ``test_reaping.py`` runs it in a pytest
process of its own and kills that process with -9. It starts processes as the suite's
tests do — an evolver with local workers, a worker, the demo's stack — writes their pids
to ``$DUALSIM_VICTIM_PIDS`` and waits to be killed."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from tui.demo import DemoSettings, DemoStack

BIN = Path(sys.executable).parent


def test_start_processes_and_wait_to_be_killed(tmp_path, endpoint):
    evolver = subprocess.Popen(
        [
            *(str(BIN / "dualsim-evolver"), "run", "--db", str(tmp_path / "v.db")),
            *("--population", "8", "--generations", "1000", "--engine", "mujoco"),
            *("--local-workers", "1", "-l", endpoint),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = subprocess.Popen(
        [sys.executable, "-m", "sims.worker", "--engine", "mujoco", "--id", "v", "-e", endpoint],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    with DemoStack(tmp_path / "demo", DemoSettings(population=8, primary_workers=1, nice=0)):
        time.sleep(8)  # the children start theirs (local workers)
        Path(os.environ["DUALSIM_VICTIM_PIDS"]).write_text(f"{evolver.pid} {worker.pid}\n")
        time.sleep(600)
