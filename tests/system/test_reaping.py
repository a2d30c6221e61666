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

from runtime.process import guarded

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


#: A command's main, as a daemon's: it stops on SIGTERM and (with the parent gone) then
#: hangs in its shutdown, as a worker whose Zenoh session would not close did.
HANGING_SHUTDOWN = """
import os, signal, sys, time
from runtime.process import stop_event
stop = stop_event(exit_with_parent=True)
print(os.getpid(), flush=True)
stop.wait()
print("stopping", flush=True)
time.sleep(600)
"""


def test_a_signal_while_the_main_thread_holds_the_stop_event_still_stops_it():
    """The evolver's SIGTERM and the kernel's parent-death SIGTERM came within one
    handler: a handler that set the event itself deadlocked on its lock for good."""
    child = """
import os, signal
from runtime.process import stop_event
stop = stop_event()
with stop._cond:  # as inside Event.set or Event.wait when the signal arrives
    os.kill(os.getpid(), signal.SIGTERM)
    sum(range(1000))  # the interpreter runs the handler here
print("stopped" if stop.wait(5) else "not stopped", flush=True)
"""
    proc = subprocess.Popen(
        [sys.executable, "-c", child], stdout=subprocess.PIPE, text=True, cwd=HERE.parents[1]
    )
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail("the process deadlocked in its SIGTERM handler")
    assert out.strip() == "stopped"


def test_an_orphan_whose_shutdown_hangs_ends_within_the_deadline():
    """SIGTERM first (the parent stopping its child), the parent killed -9 next: the
    child's shutdown hangs, and it must still end ORPHAN_EXIT_S after the parent."""
    parent = subprocess.Popen(
        [
            *(sys.executable, "-c"),
            "import subprocess, sys; subprocess.Popen([sys.executable, '-c', sys.argv[1]]).wait()",
            HANGING_SHUTDOWN,
        ],
        stdout=subprocess.PIPE,
        text=True,
        cwd=HERE.parents[1],
    )
    assert parent.stdout is not None
    pid = int(parent.stdout.readline())
    try:
        os.kill(pid, signal.SIGTERM)
        assert parent.stdout.readline().strip() == "stopping"
        parent.kill()
        parent.wait()
        deadline = time.monotonic() + 5
        while alive({pid}) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not alive({pid}), "the orphan still runs 5 s after its parent was killed"
    finally:
        if alive({pid}):
            os.kill(pid, signal.SIGKILL)


def test_a_guarded_command_runs_at_the_priority_asked_and_is_guarded_once():
    """The demo lowers its evolver's priority through the guard (no code between fork and
    exec); the test suite guards every command again, which must not nest the guard."""
    cmd = guarded([sys.executable, "-c", "import os; print(os.nice(0))"], nice=7)
    assert guarded(cmd) == cmd
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert int(out) == os.nice(0) + 7
