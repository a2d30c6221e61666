"""The README's "Deploy on several machines", run as written, on loopback.

Four folders stand for four machines (router, worker, robot laptop, operator), each
running its own processes from the bundle the README copies to it (``scp -r BUNDLE
host:``; no machine but the router's may then hold any key but its own). Only what
loopback forces is changed: the host name ``lab-pc`` becomes ``localhost``, port 7447 a
free port, and the NAO at ``nao.local`` a mock robot; the evolver is given a short run
(``--population 8 --generations 3 --serve``). The operator's console runs in tmux and
must show the run and the robot; a console-role session must see the run's progress
and the robot's state through the router.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import zenoh
from terminal import Terminal

from models.wire.keys import ROBOT_STATE, RUN_PROGRESS
from runtime.zenoh_cli import free_port
from tools.doubles.robot_stack import wait_for

pytestmark = [
    pytest.mark.world,
    pytest.mark.slow,
    pytest.mark.timeout(600),
    pytest.mark.skipif(shutil.which("tmux") is None, reason="needs tmux"),
]
BIN = Path(sys.executable).parent
README = Path(__file__).parents[2] / "README.md"
MACHINES = {
    "router machine": "router",
    "every worker machine": "worker",
    "the robot's laptop": "robot",
    "the operator": "operator",
}
#: The hosts the README copies bundles to (``scp -r BUNDLE HOST:``), as machines here.
HOSTS = {"worker-pc": "worker", "robot-laptop": "robot", "operator-pc": "operator"}


def deploy_commands() -> list[tuple[str, list[str]]]:
    """(machine, argv) of every command of the README's deploy section, in order."""
    section = README.read_text().split("## Deploy on several machines", 1)[1].split("\n## ")[0]
    machine, out = "router", []
    for block in re.findall(r"```sh\n(.*?)```", section, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            label = line.strip().lstrip("#").strip()
            if line.strip().startswith("#"):
                machine = next(m for prefix, m in MACHINES.items() if label.startswith(prefix))
            elif argv := shlex.split(line, comments=True):
                out.append((machine, argv))
    return out


def localised(argv: list[str], local: dict[str, str]) -> list[str]:
    """``argv`` with each of ``local``'s names replaced by what stands for it here."""
    out = []
    for arg in argv:
        for name, here in local.items():
            arg = arg.replace(name, here)
        out.append(arg)
    return out


def copy_bundle(argv: list[str], folders: dict[str, Path]) -> None:
    """``scp -r BUNDLE HOST:``, from the router machine to HOST's folder."""
    assert argv[:2] == ["scp", "-r"] and len(argv) == 4 and argv[3].endswith(":"), argv
    shutil.copytree(folders["router"] / argv[2], folders[HOSTS[argv[3][:-1]]] / argv[2])


def private_keys(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file() and b"PRIVATE KEY" in p.read_bytes()]


def stop_all(procs: list[subprocess.Popen]) -> None:
    """Terminate the machines' processes, the last started first; kill what lingers."""
    for proc in reversed(procs):
        proc.terminate()
    for proc in procs:
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()


def test_the_readme_deploy_commands_alone_give_a_working_secure_deployment(tmp_path, monkeypatch):
    port, naoqi = free_port(), f"tcp://127.0.0.1:{free_port()}"
    local = {"lab-pc": "localhost", ":7447": f":{port}", "tcp://nao.local:9559": naoqi}
    dirs = {m: tmp_path / m for m in MACHINES.values()}
    for d in dirs.values():
        d.mkdir()
    procs: list[subprocess.Popen] = []
    logs: dict[str, list[str]] = {}
    terminal: Terminal | None = None
    remote: list[subprocess.Popen] = []  # the worker machine's workers

    def start(machine: str, argv: list[str], wait_for_line: str | None = None) -> subprocess.Popen:
        proc = subprocess.Popen(
            [str(BIN / argv[0]), *argv[1:]],
            cwd=dirs[machine],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(proc)
        lines = logs.setdefault(f"{machine}: {argv[0]}", [])
        threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True).start()
        if wait_for_line:
            wait_for(lambda: any(wait_for_line in x for x in lines), f"{argv[0]} to be up", 60)
        return proc

    commands = deploy_commands()
    assert [m for m, _ in commands].count("worker") >= 1, commands
    tui = next(argv for _, argv in commands if argv[0] == "dualsim-tui")
    console_config = tui[tui.index("-c") + 1]
    console: zenoh.Session | None = None
    subs: list[zenoh.Subscriber] = []
    seen: dict[str, int] = {"progress": 0, "state": 0}

    def count(what: str):
        return lambda _sample: seen.__setitem__(what, seen[what] + 1)

    try:
        for machine, argv in commands:
            argv = localised(argv, local)
            tool = argv[0]
            if tool == "dualsim-pki":
                subprocess.run([str(BIN / tool), *argv[1:]], cwd=dirs[machine], check=True)
            elif tool == "scp":
                copy_bundle(argv, dirs)
            elif tool == "dualsim-router":
                for name, d in dirs.items():  # each machine holds its own key only
                    if name != "router":
                        assert len(private_keys(d)) == 1, (name, private_keys(d))
                start(machine, argv, " up")
                # The operator's session listens from the start: a short run's progress
                # is all published before the robot's side is up.
                monkeypatch.chdir(dirs["operator"])  # the configs name their files from there
                console = zenoh.open(zenoh.Config.from_file(console_config))
                subs = [
                    console.declare_subscriber(RUN_PROGRESS.wildcard(), count("progress")),
                    console.declare_subscriber(ROBOT_STATE.build(robot="nao"), count("state")),
                ]
            elif tool == "dualsim-evolver":
                start(machine, [*argv, "--population", "8", "--generations", "3", "--serve"])
            elif tool == "dualsim-bridge":
                key = dirs["router"] / "kick.db.ticket-key"
                wait_for(key.exists, "the evolver's ticket key", 60)
                shutil.copy(key, dirs[machine] / key.name)  # "a copy of the evolver's key"
                start(
                    machine, ["dualsim-mock-robot", "--naoqi", naoqi, "--as-nao"], "serving NAOqi"
                )
                start(machine, argv, "connected to NAOqi")
            elif tool == "dualsim-tui":
                command = shlex.join([str(BIN / tool), *argv[1:]])
                terminal = Terminal(f"dualsim-deploy-{port}", command, cwd=dirs[machine])
            elif tool == "dualsim-worker":
                remote.append(start(machine, argv))
            else:
                raise AssertionError(f"the README's deploy section runs {tool}: test it here")

        assert console is not None, "the README starts no router"
        wait_for(lambda: seen["state"] > 50, "the robot's state at the console", 60)
        assert terminal is not None, "the README starts no console"
        terminal.wait(lambda s: "nao (nao) standing" in s, "the robot in the console", 120)
        terminal.wait(lambda s: "finished · gen 3/3" in s, "the finished run", 300)
        assert seen["progress"] >= 1
        evolver = "".join(next(v for k, v in logs.items() if k.endswith("dualsim-evolver")))
        for worker in remote:  # their default ids are <host>-<pid>
            assert re.search(rf"worker \S+-{worker.pid} joined the", evolver), evolver[-3000:]
    except Exception:
        for name, lines in logs.items():  # every machine's log, for the failure report
            print(f"--- {name}", "".join(lines[-20:]), sep="\n")
        raise
    finally:
        for sub in subs:
            sub.undeclare()
        if console is not None:
            console.close()
        if terminal is not None:
            terminal.keys("q")
            terminal.close()
        stop_all(procs)


def test_four_remote_workers_through_the_router_are_kept_busy(tmp_path, monkeypatch):
    """The README's router, evolver and worker commands, with four workers standing in for
    remote machines (and none local to the evolver): the pool keeps them busy for at least
    95 % of the evaluating time on average."""
    port = free_port()
    local = {"lab-pc": "localhost", ":7447": f":{port}"}
    commands = [(m, a) for m, a in deploy_commands() if m in ("router", "worker")]
    folders = {m: tmp_path / m for m in MACHINES.values()}
    for d in folders.values():
        d.mkdir()
    procs: list[subprocess.Popen] = []

    def start(machine: str, argv: list[str]) -> subprocess.Popen:
        argv = localised(argv, local)
        proc = subprocess.Popen(
            [str(BIN / argv[0]), *argv[1:]],
            cwd=tmp_path / machine,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        procs.append(proc)
        return proc

    try:
        evolver = None
        for machine, argv in commands:
            tool = argv[0]
            if tool == "dualsim-pki":
                argv = localised(argv, local)
                subprocess.run([str(BIN / tool), *argv[1:]], cwd=tmp_path / machine, check=True)
            elif tool == "scp":
                copy_bundle(argv, folders)
            elif tool == "dualsim-router":
                start(machine, argv)
            elif tool == "dualsim-evolver":
                run = ["--population", "120", "--generations", "2", "--local-workers", "0"]
                evolver = start(machine, [*argv, *run])
            elif tool == "dualsim-worker" and "bullet" in argv:
                for _ in range(4):
                    start(machine, argv)
        assert evolver is not None, "the README's deploy section starts no evolver"
        assert evolver.wait(600) == 0
        from evolver.store import RunStore

        with RunStore(tmp_path / "router" / "kick.db") as store:
            busy = store.worker_busy()
        print("\nworker busy share over the run:", {w: f"{b:.1%}" for w, b in busy.items()})
        # The pool's goal is 95 % each; on this shared 2-core machine, with seven processes
        # on it, one worker's share swings by a point or two from run to run.
        assert len(busy) == 4, busy
        assert sum(busy.values()) / 4 >= 0.95 and min(busy.values()) >= 0.92, busy
    finally:
        stop_all(procs)
