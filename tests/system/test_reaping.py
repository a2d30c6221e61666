"""No process outlives the test process that started it by more than 5 s, also when that
process is killed with -9 (it can run no clean-up then)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import alive, descendants

pytestmark = pytest.mark.world
HERE = Path(__file__).parent


def test_a_test_process_killed_with_9_leaves_no_process_behind(tmp_path):
    pids = tmp_path / "pids"
    victim = subprocess.Popen(
        [
            *(sys.executable, "-m", "pytest", str(HERE / "victim_stack.py"), "-q"),
            *("-p", "no:randomly", "-p", "no:cacheprovider", "--timeout", "900"),
        ],
        env={**os.environ, "DUALSIM_VICTIM_PIDS": str(pids)},
        cwd=HERE.parents[1],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while not pids.exists():
        assert victim.poll() is None, f"the victim test ended early ({victim.returncode})"
        assert time.monotonic() < deadline, "the victim's processes did not start"
        time.sleep(0.2)
    tree = descendants(victim.pid)
    # the evolver, its local worker, the worker, the demo's evolver, its worker and its
    # validator, the mock robot, the bridge
    assert len(tree) >= 8, tree
    os.kill(victim.pid, signal.SIGKILL)
    victim.wait()
    deadline = time.monotonic() + 5
    while alive(tree) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = alive(tree)
    for pid in left:  # do not leave them to the rest of the suite
        os.kill(pid, signal.SIGKILL)
    assert not left, f"alive 5 s after the test process was killed: {sorted(left)}"
