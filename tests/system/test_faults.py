"""Fault injection on a real multi-process deployment on loopback, secure profile.

Evolution faults run a short evolution through a ``secure`` router with separate
worker processes, inject one fault while it runs, and check that the run finishes
with every evaluation stored exactly once and a consistent store. Robot faults run
a ticketed execution from a console (the console's certificate) through the router
to a ``dualsim-bridge`` process (the bridge's) on a mock robot, kill a process
mid-motion, and count the motion commands the robot received that no ticket
allowed. Each test adds a row to the fault table printed at the end of the run.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from evolver.store import unpack_population
from models.motion import genome
from models.motion.keyframes import sample_kick
from models.wire.robot_protocol import Accepted, Refused
from tools.doubles.robot_stack import RobotStack, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.faults]

BIN = Path(sys.executable).parent
POPULATION, GENERATIONS = 12, 6
RUN = f"""
[run]
population = {POPULATION}
generations = {GENERATIONS}
engine = "mujoco"
seed = 4
[sim]
episode_s = 1.0
[pool]
batch_timeout_s = 3.0
[gate]
validator_workers = 0
threshold = 1e9
"""


class Deployment:
    def __init__(self, router, tmp_path: Path) -> None:
        self.router, self.tmp = router, tmp_path
        self.workers: list[subprocess.Popen] = []
        self.run_file = tmp_path / "run.toml"
        self.run_file.write_text(RUN)
        self.db = tmp_path / "faults.db"

    def start_worker(self, i: int) -> subprocess.Popen:
        proc = subprocess.Popen(
            [
                str(BIN / "dualsim-worker"),
                "--engine",
                "mujoco",
                "--id",
                f"w{i}",
                "-c",
                str(self.router.config("worker")),
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        self.workers.append(proc)
        return proc

    def evolver(self, *args: str) -> subprocess.Popen:
        return subprocess.Popen(
            [
                str(BIN / "dualsim-evolver"),
                "run",
                "--db",
                str(self.db),
                "--local-workers",
                "0",
                "--zenoh-config",
                str(self.router.config("evolver")),
                *args,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )

    def generations_done(self) -> int:
        try:
            with sqlite3.connect(self.db) as con:
                return con.execute("SELECT COUNT(*) FROM generations").fetchone()[0]
        except sqlite3.OperationalError:
            return 0

    def wait_for_generation(self, n: int, proc: subprocess.Popen, timeout: float = 120) -> None:
        deadline = time.monotonic() + timeout
        while self.generations_done() < n:
            assert proc.poll() is None, f"the evolver exited: {proc.stderr.read()[-2000:]}"
            assert time.monotonic() < deadline, f"generation {n} never finished"
            time.sleep(0.05)

    def figures(self) -> dict:
        """``lost``: individuals no generation accounted for (neither simulated nor found
        in the cache); ``duplicated``: simulations the generations count beyond the rows
        stored (the same evaluation counted twice); ``extra``: rows stored beyond those
        counted (after a kill, the interrupted generation's stored results, which the
        resumed run then takes from the cache); ``unreferenced``: rows whose genome is
        in no generation's population."""
        with sqlite3.connect(self.db) as con:
            ok = con.execute("PRAGMA integrity_check").fetchone() == ("ok",)
            gens = con.execute("SELECT evaluations, cached FROM generations").fetchall()
            stored = [g for (g,) in con.execute("SELECT genome FROM evaluations")]
            populations = [p for (p,) in con.execute("SELECT population FROM checkpoints")]
        genomes = {genome.to_hex(bits) for p in populations for bits in unpack_population(p)}
        simulated = sum(s for s, _ in gens)
        return {
            "integrity": ok,
            "generations": len(gens),
            "lost": POPULATION * GENERATIONS - sum(s + c for s, c in gens),
            "duplicated": max(0, simulated - len(stored)),
            "extra": max(0, len(stored) - simulated),
            "unreferenced": sum(1 for g in stored if g not in genomes),
        }

    def close(self) -> None:
        for p in self.workers:
            if p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
                p.terminate()
        for p in self.workers:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.fixture
def deployment(secure_router, tmp_path):
    d = Deployment(secure_router, tmp_path)
    for i in range(3):
        d.start_worker(i)
    try:
        yield d
    finally:
        d.close()


def survive(
    d: Deployment,
    fault_table: list,
    name: str,
    inject: Callable[[subprocess.Popen], subprocess.Popen],
    interrupted: bool = False,
) -> None:
    """Run the evolution, inject the fault after generation 2, finish, record the row.
    ``interrupted``: the fault kills the evolver, so results of the generation it was
    in may be stored beyond those the generations count (at most one population)."""
    proc = d.evolver("--run-file", str(d.run_file))
    d.wait_for_generation(2, proc)
    proc = inject(proc)
    _, err = proc.communicate(timeout=300)
    figures = d.figures()
    survived = (
        proc.returncode == 0 and figures["integrity"] and figures["generations"] == GENERATIONS
    )
    fault_table.append({"fault": name, "survived": survived, **figures})
    assert survived, err[-3000:]
    assert figures["lost"] == 0 and figures["duplicated"] == 0
    assert figures["unreferenced"] == 0
    assert figures["extra"] < POPULATION if interrupted else figures["extra"] == 0


def test_kill_9_a_worker_mid_batch(deployment, fault_table):
    def inject(proc):
        os.kill(deployment.workers[0].pid, signal.SIGKILL)
        return proc

    survive(deployment, fault_table, "kill -9 a worker mid-run", inject)


def test_sigstop_a_worker(deployment, fault_table):
    def inject(proc):
        os.kill(
            deployment.workers[1].pid, signal.SIGSTOP
        )  # hung: its token lingers until the lease
        return proc

    survive(deployment, fault_table, "SIGSTOP a worker (hung, not dead)", inject)


def test_kill_and_restart_the_router_mid_run(deployment, fault_table):
    def inject(proc):
        deployment.router.kill()
        time.sleep(1.0)
        deployment.router.start()
        return proc

    survive(deployment, fault_table, "kill -9 the router, restart it 1 s later", inject)


def test_kill_9_the_evolver_and_resume(deployment, fault_table):
    def inject(proc):
        proc.kill()
        proc.wait()
        return deployment.evolver("--resume")

    survive(deployment, fault_table, "kill -9 the evolver, then --resume", inject, True)


def test_a_second_evolver_on_the_same_store(deployment, fault_table):
    def inject(proc):
        os.kill(proc.pid, signal.SIGSTOP)  # held mid-run: it cannot finish (and let go) first
        try:
            second = deployment.evolver("--resume")
            _, err = second.communicate(timeout=60)
        finally:
            os.kill(proc.pid, signal.SIGCONT)
        assert second.returncode == 2 and "in use by another evolver" in err
        return proc

    survive(deployment, fault_table, "a second evolver on the same store (refused)", inject)


#: The tickets play 1 s of motion time (2 s at speed 0.5), then watch 0.2 s.
PLAYBACK = {"episode_s": 1.0, "settle_s": 0.2}


def robot_stack(router, tmp_path: Path, **kwargs) -> RobotStack:
    names = ("console.operator", "bridge.mock1", "evolver")
    configs = tuple(router.config(name) for name in names)
    stack = RobotStack(tmp_path, zenoh_configs=configs, **PLAYBACK, **kwargs)
    stack.heartbeats(True)
    return stack


def idle_for(stack: RobotStack, states: int) -> None:
    """Let the bridge publish ``states`` more states (it would act in that time)."""
    seq = stack.state.seq
    stack.wait(lambda: stack.state is not None and stack.state.seq >= seq + states, "states")


def test_kill_9_the_bridge_mid_execution(secure_router, tmp_path, fault_table):
    with robot_stack(secure_router, tmp_path) as s:
        motion = sample_kick()
        ticket = s.ticket(motion, 0.5)
        reply = s.execute(motion, 0.5, ticket=ticket)
        assert isinstance(reply, Accepted), reply
        s.wait_running(reply.execution, 0.2)
        generator = s.mock.world.generator
        killed = time.monotonic()
        s.kill_bridge()
        wait_for(lambda: not generator.busy(), "the robot to run out of motion", 3.0)
        ran_on = time.monotonic() - killed
        commands = s.motion_commands()
        s.start_bridge()
        outcome = s.final_outcome(reply.execution)
        replay = s.execute(motion, 0.5, ticket=ticket)
        idle_for(s, 50)
        unticketed = s.motion_commands() - commands
    survived = ran_on < 1.3 and outcome.state == "aborted" and isinstance(replay, Refused)
    fault_table.append(
        {
            "fault": f"kill -9 the bridge mid-motion (robot stopped {ran_on:.2f} s later)",
            "survived": survived,
            "unticketed_moves": unticketed,
        }
    )
    assert survived, (ran_on, outcome, replay)
    assert "bridge stopped during this execution" in outcome.reason
    assert unticketed == 0


def test_kill_9_the_mock_robot_mid_execution(secure_router, tmp_path, fault_table):
    with robot_stack(secure_router, tmp_path, mock_process=True) as s:
        motion = sample_kick()
        ticket = s.ticket(motion, 0.5)
        reply = s.execute(motion, 0.5, ticket=ticket)
        assert isinstance(reply, Accepted), reply
        s.wait_running(reply.execution, 0.2)
        s.kill_mock_process()
        outcome = s.final_outcome(reply.execution)
        s.start_mock_process()
        s.wait_state(lambda st: st.connected, "the bridge to reconnect")
        replay = s.execute(motion, 0.5, ticket=ticket)
        idle_for(s, 50)
        unticketed = s.motion_commands()
        again = s.execute(motion, 0.5)
        finished = s.final_outcome(again.execution) if isinstance(again, Accepted) else None
    survived = (
        outcome.state == "aborted"
        and isinstance(replay, Refused)
        and finished is not None
        and finished.state == "transferred"
    )
    fault_table.append(
        {
            "fault": "kill -9 the mock robot mid-motion, restart it",
            "survived": survived,
            "unticketed_moves": unticketed,
        }
    )
    assert survived, (outcome, replay, again, finished)
    assert "NAOqi link" in outcome.reason
    assert unticketed == 0
