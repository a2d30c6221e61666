"""``dualsim-tui --demo``: the whole local stack on embedded defaults, in a fresh folder.

An evolver with local workers (PyBullet evolves, MuJoCo validates: the paper's
direction) on a new SQLite file, serving the gate after the run;
the mock robot; a bridge on it holding the evolver's ticket key. The settings are
small enough to reach a validated kick in about three minutes on two cores: the demo
evolves at the speed its robot may play (0.5, then a settle second), so what evolution
keeps is what the gate checks and the robot runs.

The evolver runs at a lower CPU priority (``nice``) so the console and the mock
robot's real-time world keep their share. Every process is told to stop with its
parent (Linux ``PR_SET_PDEATHSIG``), and the bridge and the mock robot also watch for
it themselves (``--exit-with-parent``: a bridge once outlived a killed console), so even
a killed console leaves none behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from models.gate.rules import GateConfig
from models.gate.speeds import speed_text
from models.gate.tickets import load_or_create_key
from models.motion.seeds import shipped_seeds
from models.vocab import ENGINE_NAMES, Engine
from runtime.process import child_env, guarded
from runtime.zenoh_cli import LOOPBACK_ANY, ZenohOptions, free_port

STOP_TIMEOUT_S = 20.0


@dataclass(frozen=True)
class DemoSettings:
    population: int = 24
    generations: int = 80
    seed: int = 1
    engine: str = Engine.BULLET
    #: Evolve at the speed the robot plays, with a settle second after the motion.
    speed: float = 0.5
    settle_s: float = 1.0
    validator: str = Engine.MUJOCO
    #: Standing still scores 500; 800 needs the ball 0.6 m forward without a fall.
    threshold: float = 800.0
    trials: int = 5
    primary_workers: int = 2
    max_speed: float = 0.5
    robot: str = "mock"
    nice: int = 10
    #: More ``dualsim-bridge`` flags (the tests shorten the motion and lower its maximum).
    bridge_args: tuple[str, ...] = ()
    #: Kicks an earlier run of these settings evolved (``python -m tools.demo_seeds``):
    #: generation 0 starts from them and the gate judges them at once, so the demo has
    #: a validated kick to run within a minute while its own evolution goes on.
    seeds: tuple[str, ...] = field(default_factory=lambda: shipped_seeds("demo").genomes)

    def speeds(self) -> list[float]:
        """The gate's speeds the demo's robot may be offered (no faster than its maximum)."""
        return [v for v in GateConfig().speeds if v <= self.max_speed]

    def run_file(self) -> str:
        seeds = "".join(f'  "{g}",\n' for g in self.seeds)
        speeds = ", ".join(f"{v:g}" for v in self.speeds())
        return (
            f"[run]\npopulation = {self.population}\ngenerations = {self.generations}\n"
            f'seed = {self.seed}\nengine = "{self.engine}"\n'
            f"speed = {self.speed}\nsettle_s = {self.settle_s}\n"
            f"seeds = [\n{seeds}]\n\n"
            f"[gate]\nthreshold = {self.threshold}\ntrials = {self.trials}\n"
            f"validator_workers = 1\nmax_speed = {self.max_speed}\n"
            f"speeds = [{speeds}]\nramp = [{speeds}]\n\n"
            f'[[gate.stages]]\nengine = "{self.validator}"\n'
        )

    def note(self, folder: Path) -> str:
        return (
            f"[b]Demo[/]: {ENGINE_NAMES[self.engine]} evolves (population {self.population}, "
            f"{self.generations} generations, at speed {self.speed:g}), "
            f"{ENGINE_NAMES[self.validator]} validates "
            f"(its unperturbed play and {self.trials} perturbed trials at each speed "
            f"{', '.join(speed_text(v) for v in self.speeds())}); "
            f"a generation's best becomes a candidate from fitness {self.threshold:.0f} (standing "
            f"still scores 500). Mock robot [b]{self.robot}[/], speed at most "
            f"{self.max_speed:g}. When a candidate is [green]validated[/], select it in the Gate "
            f"view (2) and press [b]e[/]. Files: {folder}"
        )


class DemoStack:
    """``with DemoStack(folder) as stack: ...`` runs the stack; leaving stops all of it."""

    def __init__(self, folder: Path, settings: DemoSettings | None = None) -> None:
        self.folder = folder
        self.settings = settings or DemoSettings()
        self.console_endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.evolver_endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.bridge_endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.naoqi_url = f"tcp://127.0.0.1:{free_port()}"
        self.run_id = "demo"
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs: list[IO[bytes]] = []
        self._reported: set[str] = set()

    def zenoh_options(self, listen: bool = True) -> ZenohOptions:
        """A console's session: it connects to the evolver and the bridge and (the demo's
        own console) listens where they connect too, so whichever comes up second finds
        the other at once. Another console (a test's) listens on a free loopback port."""
        here = self.console_endpoint if listen else LOOPBACK_ANY
        settings = [
            ("mode", '"peer"'),
            ("connect/endpoints", json.dumps([self.evolver_endpoint, self.bridge_endpoint])),
            ("listen/endpoints", json.dumps([here])),
            ("scouting/multicast/enabled", "false"),
        ]
        return ZenohOptions(None, tuple(settings))

    @property
    def db(self) -> Path:
        return self.folder / "demo.db"

    def start(self) -> None:
        s = self.settings
        self.folder.mkdir(parents=True, exist_ok=True)
        run_file = self.folder / "run.toml"
        run_file.write_text(s.run_file())
        key = self.db.with_name(self.db.name + ".ticket-key")
        load_or_create_key(key)  # the bridge needs it before the evolver would make it
        py = sys.executable
        self._spawn(
            "evolver",
            [
                *(py, "-m", "evolver.cli", "run", "--db", str(self.db)),
                *("--run-file", str(run_file)),
                *("--local-workers", str(s.primary_workers), "--run-id", self.run_id, "--serve"),
                *("-l", self.evolver_endpoint, "-e", self.console_endpoint),
            ],
            nice=s.nice,
        )
        self._spawn(
            "mock-robot",
            [py, "-m", "sims.mock_robot.cli", "--naoqi", self.naoqi_url, "--exit-with-parent"],
        )
        self._spawn(
            "bridge",
            [
                *(py, "-m", "nao_bridge.cli", "--naoqi", self.naoqi_url, "--robot", s.robot),
                *("--target", "mock", "--ticket-key", str(key), "--max-speed", str(s.max_speed)),
                *("-l", self.bridge_endpoint),
                *("-e", self.evolver_endpoint, "-e", self.console_endpoint),
                "--exit-with-parent",
                *s.bridge_args,
            ],
        )

    def _spawn(self, name: str, cmd: list[str], nice: int = 0) -> None:
        log = open(self.folder / f"{name}.log", "ab")  # noqa: SIM115 (closed in stop)
        self._logs.append(log)
        self.procs[name] = subprocess.Popen(
            guarded(cmd, nice=nice),
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
            start_new_session=True,
            env=child_env(),
        )

    def problems(self) -> list[str]:
        """One line for each process that has ended since the last call."""
        out = []
        for name, proc in self.procs.items():
            code = proc.poll()
            if code is not None and name not in self._reported:
                self._reported.add(name)
                out.append(f"demo {name} exited with code {code}: see {self.folder}/{name}.log")
        return out

    def stop(self) -> None:
        """SIGTERM the bridge (it stops the robot) and wait, then the mock robot and the
        evolver together; whatever outlives STOP_TIMEOUT_S is killed with its children."""
        for group in (("bridge",), ("mock-robot", "evolver")):
            procs = [self.procs[n] for n in group if n in self.procs]
            for proc in procs:
                if proc.poll() is None:
                    proc.send_signal(signal.SIGTERM)
            for proc in procs:
                try:
                    proc.wait(STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    with contextlib.suppress(ProcessLookupError):
                        os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        for log in self._logs:
            log.close()
        self._logs.clear()

    def __enter__(self) -> DemoStack:
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
