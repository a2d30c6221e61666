"""Finding 1: on one machine nothing listens beyond loopback.

Every role's real process is started as an operator would start it (the commands'
defaults, and the whole ``dualsim-tui --demo``), and the kernel's socket table is read
for each one's pid (``ss``, not our own code): no TCP listener and no bound UDP socket
may have an address beyond loopback. Zenoh's own default for a peer is
``tcp/[::]:0``, every interface, which is what a connecting role got before.
"""

from __future__ import annotations

import contextlib
import ipaddress
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from terminal import Terminal

from models.gate.tickets import load_or_create_key
from runtime.zenoh_cli import free_endpoint, free_port

pytestmark = [
    pytest.mark.world,
    pytest.mark.timeout(600),  # every role of the stack on a shared machine
    pytest.mark.skipif(
        shutil.which("ss") is None or shutil.which("tmux") is None, reason="needs ss and tmux"
    ),
]
BIN = Path(sys.executable).parent
RUN_FILE = (
    '[run]\npopulation = 4\ngenerations = 1\nengine = "mujoco"\n'
    "[sim]\nepisode_s = 0.5\n[gate]\nvalidator_workers = 0\nthreshold = 1e9\n"
)


def sockets(pid: int) -> list[tuple[str, str, str]]:
    """(protocol, state, local address) of every TCP and UDP socket of ``pid``."""
    out = subprocess.run(["ss", "-Htuanp"], capture_output=True, text=True, check=True).stdout
    return [
        (f[0], f[1], f[4])
        for line in out.splitlines()
        if re.search(rf"pid={pid},", line) and len(f := line.split()) >= 6
    ]


def is_loopback(local: str) -> bool:
    host = local.rsplit(":", 1)[0].strip("[]").split("%", 1)[0]
    if host == "*":
        return False
    ip = ipaddress.ip_address(host)
    mapped = getattr(ip, "ipv4_mapped", None)
    return (mapped or ip).is_loopback


def listens(pid: int) -> bool:
    return any(state == "LISTEN" for _, state, _ in sockets(pid))


def open_to_the_network(pid: int) -> list[str]:
    return [f"{p} {s} {local}" for p, s, local in sockets(pid) if not is_loopback(local)]


def processes() -> dict[int, tuple[int, str]]:
    """pid -> (parent pid, command line) of every process now."""
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, IndexError, ValueError):
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            out[int(stat.parent.name)] = (ppid, cmdline)
    return out


def descendants(root: int) -> dict[int, str]:
    table, found, todo = processes(), {}, [root]
    while todo:
        parent = todo.pop()
        for pid, (ppid, cmdline) in table.items():
            if ppid == parent and pid not in found:
                found[pid] = cmdline
                todo.append(pid)
    return found


def poll(predicate: Callable[[], object], what: str, timeout: float = 180.0) -> object:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if value := predicate():
            return value
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")


def opened(named: dict[str, int]) -> dict[str, list[str]]:
    """What each named process and every process it started has open beyond loopback."""
    pids = dict(named)
    for name, pid in named.items():
        pids |= {f"{name}'s child {c}": c for c in descendants(pid)}
    return {name: open_to_the_network(pid) for name, pid in pids.items()}


def role_pids(root: int, roles: dict[str, str]) -> dict[str, int]:
    """role -> pid, for each role whose command-line mark is in a descendant of ``root``
    that listens already (so its session is open)."""
    found = {}
    for pid, cmdline in descendants(root).items():
        for role, mark in roles.items():
            if mark in cmdline and role not in found and listens(pid):
                found[role] = pid
    return found if len(found) == len(roles) else {}


@contextlib.contextmanager
def started(procs: list[subprocess.Popen]) -> Iterator[list[subprocess.Popen]]:
    try:
        yield procs
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def test_every_role_started_with_its_defaults_listens_on_loopback_only(tmp_path):
    """The commands of "Running an evolution" and "The robot", with only an ephemeral
    port where a command would take a fixed one (the evolver's and the router's)."""
    evolver_at = free_endpoint()
    naoqi = f"tcp://127.0.0.1:{free_port()}"
    (tmp_path / "run.toml").write_text(RUN_FILE)
    key = tmp_path / "kick.db.ticket-key"
    load_or_create_key(key)

    def spawn(*argv: str) -> subprocess.Popen:
        return subprocess.Popen(
            [str(BIN / argv[0]), *argv[1:]],
            cwd=tmp_path,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    terminal = None
    with started([]) as procs:
        try:
            procs.append(spawn("dualsim-router", "-l", free_endpoint()))
            procs.append(
                spawn(
                    *("dualsim-evolver", "run", "--db", "kick.db", "--run-file", "run.toml"),
                    *("--local-workers", "1", "--serve", "-l", evolver_at),
                )
            )
            procs.append(spawn("dualsim-worker", "--engine", "mujoco", "-e", evolver_at))
            procs.append(spawn("dualsim-mock-robot", "--naoqi", naoqi))
            procs.append(
                spawn(
                    *("dualsim-bridge", "--naoqi", naoqi, "--robot", "r1", "--target", "mock"),
                    *("--ticket-key", str(key), "-e", evolver_at),
                )
            )
            terminal = Terminal(
                f"dualsim-f01-{free_port()}",
                f"{BIN / 'dualsim-tui'} -e {evolver_at} --robot r1",
                cwd=tmp_path,
            )
            pids = {
                name: proc.pid
                for name, proc in zip(
                    ("router", "evolver", "worker", "mock robot", "bridge"), procs, strict=True
                )
            }
            for name, pid in pids.items():
                poll(lambda pid=pid: listens(pid), f"the {name} to listen")
            pids |= poll(
                lambda: role_pids(procs[1].pid, {"local worker": "sims.worker"}),
                "the evolver's local worker",
            )
            pids |= poll(lambda: role_pids(terminal.pid, {"console": "dualsim-tui"}), "the console")
            found = opened(pids)
        finally:
            if terminal is not None:
                terminal.keys("q")
                terminal.close()
    assert found == {name: [] for name in found}


def test_every_process_of_the_demo_listens_on_loopback_only(tmp_path):
    """``dualsim-tui --demo`` as ``make demo`` runs it: the console, the evolver, its
    local workers, the mock robot and the bridge; and they still reach each other on
    loopback (the console shows the robot standing and a generation done)."""
    roles = {
        "evolver": "evolver.cli",
        "worker": "sims.worker",
        "mock robot": "sims.mock_robot.cli",
        "bridge": "nao_bridge.cli",
    }
    terminal = Terminal(
        f"dualsim-f01-demo-{free_port()}",
        f"{BIN / 'dualsim-tui'} --demo --demo-dir {tmp_path / 'demo'}",
        cwd=tmp_path,
    )
    try:
        console = poll(lambda: role_pids(terminal.pid, {"console": "dualsim-tui"}), "the console")
        poll(lambda: role_pids(console["console"], roles), "the demo's roles")
        terminal.wait(lambda s: "mock (mock) standing" in s, "the robot in the console", 180)
        terminal.wait(lambda s: re.search(r"gen [1-9]\d*/\d+", s), "a generation done", 300)
        found = opened(console)
    finally:
        terminal.keys("q")
        terminal.wait(lambda s: "CONSOLE-EXITED" in s, "the console to quit", 60)
        terminal.close()
    assert len(found) >= 1 + len(roles)
    assert found == {name: [] for name in found}
