"""A finished short run whose evolver keeps serving its gate, for the gate's tests and the
lab's (which need the store to themselves: :func:`stop_evolver`)."""

from __future__ import annotations

import fcntl
import json
import pickle
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import zenoh
from loopback import session_config
from short_run import RAMP_GATE, SHORT_RUN

from models.wire.candidates import CandidateView, GateReply, GateRequest
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_CANDIDATE, RUN_GATE
from runtime.zenoh_cli import free_endpoint

BIN = Path(sys.executable).parent
RUN = SHORT_RUN + RAMP_GATE
#: The served evolver of each run store, for a test that needs the store to itself.
EVOLVERS: dict[Path, subprocess.Popen] = {}


def ask(session: zenoh.Session, verb: str, **fields) -> tuple[bool, object]:
    payload = GateRequest(verb, **fields).encode() if fields else None
    replies = list(session.get(RUN_GATE.build(run="grun", verb=verb), payload=payload, timeout=30))
    assert len(replies) == 1
    r = replies[0]
    if r.ok is not None:
        return True, GateReply.decode(r.ok.payload.to_bytes()).to_dict()
    return False, decode_error(r.err.payload.to_bytes())


@dataclass(frozen=True)
class JudgedRun:
    """A finished short run, evolved and judged once per test process: its store (with
    the ticket key) and every candidate update the live run published."""

    folder: Path
    updates: tuple[dict, ...]

    def copy_to(self, folder: Path) -> Path:
        """The store and its ticket key in ``folder``; the template stays as it was."""
        for f in self.folder.iterdir():
            if f.name.startswith("gate.db") and not f.name.endswith(".lock"):
                shutil.copy2(f, folder / f.name)
        return folder / "gate.db"


def start_evolver(db: Path, endpoint: str, listen: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            *(str(BIN / "dualsim-evolver"), "run", "--db", str(db), *args),
            *("--local-workers", "2", "--serve", "-e", endpoint, "-l", listen),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.fixture(scope="session")
def judged_run(tmp_path_factory: pytest.TempPathFactory, worker_id: str) -> JudgedRun:
    """The short run evolved and judged live once per test run: each test then serves a
    copy of it (evolving one per test cost half a minute each, a third of the gate's
    tests' time). Test processes of one run share it: the first builds it under a lock
    in their common folder, the others wait for it and read it."""
    base = tmp_path_factory.getbasetemp()
    shared = base if worker_id == "master" else base.parent
    with open(shared / "judged-run.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        folder, kept = shared / "judged-run", shared / "judged-run" / "updates.pickle"
        if not kept.exists():
            shutil.rmtree(folder, ignore_errors=True)  # what a failed build left
            folder.mkdir()
            kept.write_bytes(pickle.dumps(_judge(folder)))
        return JudgedRun(folder, pickle.loads(kept.read_bytes()))


def _judge(folder: Path) -> tuple[dict, ...]:
    """Evolve and judge the short run live in ``folder``: every candidate update it
    published."""
    updates: list[dict] = []
    judged = threading.Condition()

    def on_candidate(sample: zenoh.Sample) -> None:
        with judged:
            updates.append(CandidateView.decode(sample.payload.to_bytes()).to_dict())
            judged.notify_all()

    config = folder / "run.toml"
    config.write_text(RUN)
    endpoint = free_endpoint()
    with zenoh.open(session_config(listen=[endpoint])) as session:
        sub = session.declare_subscriber(RUN_CANDIDATE.wildcard(run="grun"), on_candidate)
        db = folder / "gate.db"
        proc = start_evolver(
            db, endpoint, free_endpoint(), "--run-file", str(config), "--run-id", "grun"
        )
        try:
            with judged:
                ok = judged.wait_for(
                    lambda: (
                        len({u["id"] for u in updates}) >= 2
                        and all(u["verdict"] for u in latest(updates).values())
                    ),
                    timeout=180,
                )
            assert ok, "no judged candidates in time"
        finally:
            stop_evolver(proc)
            sub.undeclare()
    return tuple(updates)


@pytest.fixture
def served_run(tmp_path, endpoint, endpoint2, zsession, judged_run):
    """A copy of the judged run, served by its own evolver (``--resume --serve``);
    the live run's candidate updates, and those this evolver publishes, in ``updates``."""
    updates: list[dict] = list(judged_run.updates)
    sub = zsession.declare_subscriber(
        RUN_CANDIDATE.wildcard(run="grun"),
        lambda sample: updates.append(CandidateView.decode(sample.payload.to_bytes()).to_dict()),
    )
    db = judged_run.copy_to(tmp_path)
    proc = start_evolver(db, endpoint, endpoint2, "--resume")
    EVOLVERS[db] = proc
    try:
        deadline = time.monotonic() + 120
        while not gate_answers(zsession):
            assert proc.poll() is None, f"the evolver ended: {proc.communicate()[1][-2000:]}"
            assert time.monotonic() < deadline, "the resumed evolver does not serve its gate"
            time.sleep(0.2)
        yield db, zsession, updates
    finally:
        sub.undeclare()
        if EVOLVERS.pop(db).returncode is None:  # not stopped by the test
            stop_evolver(proc)


def gate_answers(session: zenoh.Session) -> bool:
    replies = list(
        session.get(
            RUN_GATE.build(run="grun", verb="list"),
            payload=GateRequest("list").encode(),
            timeout=2,
        )
    )
    return any(r.ok is not None for r in replies)


def stop_evolver(proc: subprocess.Popen) -> None:
    """Stop a served evolver (SIGTERM), reading what it wrote, so the store has no writer."""
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)


def latest(updates: list[dict]) -> dict[str, dict]:
    return {u["id"]: u for u in updates}


def listed_json(db: Path, *args: str) -> list[dict]:
    listed = subprocess.run(
        [str(BIN / "dualsim-gate"), "list", "--db", str(db), "--json", *args],
        capture_output=True,
        text=True,
        check=False,
    )
    assert listed.returncode == 0, listed.stderr
    return json.loads(listed.stdout)


def lab_cli(*args: str) -> subprocess.CompletedProcess:
    """``dualsim-lab ARGS`` on one local worker per family (as a module: the worktree's code)."""
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "lab.cli",
            *args,
            "--local-workers",
            "1",
            "-l",
            free_endpoint(),  # a fixed port collides with another run of the suite
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
