"""The console in a real terminal (tmux), read off the screen as an operator would: alone
on an empty network, and ``dualsim-tui --demo`` from start to a motion run on the mock
robot (the key-to-screen times on the way are reported, not judged: that figure is
``dualsim-lab bench console``'s), no process left behind after quitting, and none after the
console is killed with -9."""

from __future__ import annotations

import os
import re
import shutil
import signal
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from processes import alive, descendants
from terminal import Terminal

BIN = Path(sys.executable).parent
pytestmark = [
    pytest.mark.world,
    pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux"),
]
ROW = re.compile(r"^ ?(c\d{4}-[0-9a-f]{8})\s+\d+\s+(\w+)", re.M)
OFFERED = re.compile(r"offered: ([\d., ]+)\)")
GATE_HEADER = re.compile(r"candidate\s+gen\s+state\s+fitness")


@pytest.fixture
def terminal() -> Iterator[Callable[[str], Terminal]]:
    opened: list[Terminal] = []

    def open_(command: str) -> Terminal:
        t = Terminal(f"dualsim-test-{os.getpid()}-{len(opened)}", command)
        opened.append(t)
        return t

    yield open_
    for t in opened:
        t.close()


def test_alone_the_console_says_what_is_missing_and_quits(terminal, endpoint):
    t = terminal(f"{BIN / 'dualsim-tui'} -e {endpoint}")
    t.wait(lambda s: "no evolver" in s and "no bridge" in s, "the top bar")
    assert "SPACE = E-STOP" in t.screen()
    t.wait(lambda s: "No evolver" in s, "the Run view's word")
    t.keys("3")
    t.wait(lambda s: "No bridge" in s, "the Robot view")
    t.keys("space")
    t.keys("4")
    t.wait(lambda s: "no bridge acknowledged" in s, "the unanswered e-stop in the log")
    t.keys("q")
    t.wait(lambda s: "CONSOLE-EXITED 0" in s, "the console to quit", timeout=20)


def test_the_demo_killed_with_9_at_its_console_leaves_no_process_behind(terminal, tmp_path):
    t = terminal(f"{BIN / 'dualsim-tui'} --demo --demo-dir {tmp_path / 'demo'}")
    t.wait(lambda s: "run demo running" in s and "mock (mock) standing" in s, "the stack", 180)
    stack = descendants(t.pid)
    (console,) = map(int, Path(f"/proc/{t.pid}/task/{t.pid}/children").read_text().split())
    assert len(stack) >= 7  # console, evolver, 3 workers, mock robot, bridge
    os.kill(console, signal.SIGKILL)
    deadline = time.monotonic() + 5
    while alive(stack) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = alive(stack)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"alive 5 s after the console was killed: {sorted(left)}"


@pytest.mark.timeout(900)
@pytest.mark.slow
def test_the_demo_from_start_to_a_motion_on_the_mock_robot(terminal, tmp_path, figures):
    started = time.monotonic()
    t = terminal(f"{BIN / 'dualsim-tui'} --demo --demo-dir {tmp_path / 'demo'}")
    t.wait(lambda s: "run demo running" in s and "mock (mock) standing" in s, "the stack", 180)
    stack = descendants(t.pid)
    assert len(stack) >= 7  # console, evolver, 3 workers, mock robot, bridge

    t.keys("2")
    cid = t.wait(
        lambda s: next((c for c, state in ROW.findall(s) if state == "validated"), None),
        "a validated candidate",
        timeout=600,
    )
    validated_at = time.monotonic() - started

    rows = t.wait(lambda s: ROW.findall(s), "the table")
    t.keys(*["Down"] * [c for c, _ in rows].index(cid))
    t.wait(lambda s: f"{cid} · generation" in s, f"{cid} highlighted")

    # Key to screen while the evolver keeps both cores busy: back and forth between the
    # Gate view and the Robot view, which offers the candidate's validated speeds.
    t.keys("3")
    offered = t.wait(lambda s: OFFERED.search(s), "the speeds offered for the candidate")
    assert offered.group(1).split(", "), f"{cid} is offered at no speed"
    views = (("2", lambda s: GATE_HEADER.search(s)), ("3", lambda s: OFFERED.search(s)))
    latencies = []
    for i in range(12):
        key, seen = views[i % 2]
        pressed = time.monotonic()
        t.keys(key)
        t.wait(seen, f"view {key}", timeout=15)
        latencies.append(time.monotonic() - pressed)
    load = os.getloadavg()[0]
    t.keys("2")
    t.keys("e")
    t.wait(lambda s: "Executing" in s and "♥" in s, "the execution and its heartbeat", 30)
    result = t.wait(
        lambda s: re.search(r"Execution \w+: (transferred|fell|aborted)", s), "the outcome", 120
    )
    executed_at = time.monotonic() - started

    t.keys("q")
    t.wait(lambda s: "CONSOLE-EXITED 0" in s, "the demo to stop", timeout=60)
    assert not alive(stack), f"left behind: {alive(stack)}"
    figures.append(
        f"demo: validated {cid} after {validated_at:.0f} s, executed it "
        f"({result.group(1)}) after {executed_at:.0f} s (offered at {offered.group(1)}); "
        f"key to screen under load "
        f"{load:.1f}: median {1000 * statistics.median(latencies):.0f} ms, "
        f"max {1000 * max(latencies):.0f} ms"
    )
    assert result.group(1) == "transferred", "the demo's first validated kick fell on the mock"
