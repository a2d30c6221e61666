"""A finished short run whose evolver keeps serving its gate, for the gate's tests and the
lab's (which need the store to themselves: :func:`stop_evolver`)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import zenoh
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


@pytest.fixture
def served_run(tmp_path, endpoint, endpoint2, zsession):
    """A finished short run whose evolver keeps serving the gate; candidate updates
    collected from Zenoh."""
    updates: list[dict] = []
    judged = threading.Condition()

    def on_candidate(sample: zenoh.Sample) -> None:
        with judged:
            updates.append(CandidateView.decode(sample.payload.to_bytes()).to_dict())
            judged.notify_all()

    sub = zsession.declare_subscriber(RUN_CANDIDATE.wildcard(run="grun"), on_candidate)
    config = tmp_path / "run.toml"
    config.write_text(RUN)
    db = tmp_path / "gate.db"
    proc = subprocess.Popen(
        [
            str(BIN / "dualsim-evolver"),
            "run",
            "--db",
            str(db),
            "--config",
            str(config),
            "--local-workers",
            "2",
            "--run-id",
            "grun",
            "--serve",
            "-e",
            endpoint,
            "-l",
            endpoint2,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    EVOLVERS[db] = proc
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
        yield db, zsession, updates
    finally:
        sub.undeclare()
        if EVOLVERS.pop(db).returncode is None:  # not stopped by the test
            stop_evolver(proc)


def stop_evolver(proc: subprocess.Popen) -> None:
    """Stop a served evolver (SIGTERM), reading what it wrote, so the store has no writer."""
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)


def latest(updates: list[dict]) -> dict[str, dict]:
    return {u["id"]: u for u in updates}


def listed_json(db: Path) -> list[dict]:
    listed = subprocess.run(
        [str(BIN / "dualsim-gate"), "list", "--db", str(db), "--json"],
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
