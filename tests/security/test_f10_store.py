"""Issue 27, finding 10: a store that never hangs, and has one writer.

From outside, with a real SQLite file: another process's connection holds the write lock
(as a second writer, a backup tool or a crashed command would), so ``BEGIN IMMEDIATE``
fails with "database is locked"; the store must answer the next call once it is free,
and its reads must not need the write lock at all. And the gate CLI, finding no evolver
answering on its Zenoh, must not write a store an evolver holds.
"""

from __future__ import annotations

import sqlite3
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from evolver.gate.tables import GateStore
from evolver.store import RunStore
from evolver.store_access import exclusive
from models.motion import genome
from models.runconfig import RunConfig
from runtime.zenoh_cli import free_endpoint

BIN = Path(sys.executable).parent
#: Far above the store's busy timeout (5 s): a call that does not end by then hangs.
HANG_S = 30.0


def in_thread(call: Callable[[], Any]) -> tuple[bool, Any]:
    """(ended, what it returned or raised), waiting at most HANG_S."""
    out: list[Any] = []

    def run() -> None:
        try:
            out.append(call())
        except Exception as exc:  # the test looks at what it was
            out.append(exc)

    thread = threading.Thread(target=run, daemon=True)  # a hung call must not hang pytest
    thread.start()
    thread.join(HANG_S)
    return (not thread.is_alive(), out[0] if out else None)


@pytest.fixture
def store(tmp_path) -> Iterator[RunStore]:
    config = RunConfig()
    with RunStore(tmp_path / "run.db") as s:
        s.create_run("r1", config.to_file_dict(), config.config_id(), {}, "set")
        GateStore(s).add("c1", "0" * genome.HEX_DIGITS, "ab" * 32, 1, 900.0)
        yield s


@pytest.fixture
def writer(store: RunStore) -> Iterator[sqlite3.Connection]:
    """Another connection, holding the store's write lock until the test lets go."""
    other = sqlite3.connect(store.path, isolation_level=None)
    other.execute("BEGIN IMMEDIATE")
    try:
        yield other
    finally:
        other.close()


def test_a_failing_transaction_does_not_hang_the_next_one(store, writer):
    ended, failed = in_thread(lambda: store.audit("test", "blocked", {}))
    assert ended, "a write blocked by another writer never returned"
    assert isinstance(failed, Exception) and "database is locked" in str(failed)
    writer.execute("ROLLBACK")
    ended, result = in_thread(lambda: store.audit("test", "after", {}))
    assert ended, "the store hangs after a failed BEGIN IMMEDIATE (its lock was kept)"
    assert not isinstance(result, Exception), result
    assert [e["event"] for e in store.audit_log()][-1] == "after"


def test_reads_do_not_take_the_write_lock(store, writer):
    gates = GateStore(store)
    for read in (store.run, store.generations, store.audit_log, gates.all, lambda: gates.get("c1")):
        ended, result = in_thread(read)
        assert ended and not isinstance(result, Exception), f"{read}: {result}"
    assert gates.get("c1").state == "evolved"
    ended, opened = in_thread(lambda: GateStore(RunStore(store.path)).all())  # a reader opens it
    assert ended and not isinstance(opened, Exception), opened


@pytest.mark.world
def test_the_gate_cli_refuses_to_write_a_store_an_evolver_holds(store):
    """The evolver holds the store's owner lock while it serves; the CLI is on another
    Zenoh network, so no evolver answers it within its 3 s."""
    with sqlite3.connect(store.path) as con:
        before = con.execute("SELECT COUNT(*) FROM transitions").fetchone()[0]
    with exclusive(store.path):  # what dualsim-evolver run holds from start to end
        done = subprocess.run(
            [
                *(
                    str(BIN / "dualsim-gate"),
                    "reject",
                    "--candidate",
                    "c1",
                    "--db",
                    str(store.path),
                ),
                *("-e", free_endpoint(), "-l", free_endpoint()),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert done.returncode != 0, done.stdout
    assert "in use by another evolver" in done.stderr and "nothing was written" in done.stderr
    with sqlite3.connect(store.path) as con:
        state = con.execute("SELECT state FROM candidates WHERE id = 'c1'").fetchone()[0]
        after = con.execute("SELECT COUNT(*) FROM transitions").fetchone()[0]
    assert (state, after) == ("evolved", before)
