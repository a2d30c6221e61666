"""``dualsim-gate ledger`` on a store: one robot's ledger, or the robots to choose from."""

from __future__ import annotations

import json
import sqlite3

from evolver.gate.cli import main
from evolver.gate.tables import GateStore
from evolver.store import RunStore
from models.runconfig import RunConfig


def store_with(path, robots: list[str]):
    with RunStore(path) as store:
        store.create_run(path.stem, RunConfig().to_file_dict(), "cfg", {}, "set")
        gate = GateStore(store)
        for i, robot in enumerate(robots):
            summary = {"rms_error": 0.02, "peak_temperature": [40.0 + i] * 24}
            gate.put_execution(f"x{i}", "c0001-ab", robot, "mock", 0.25, "transferred", summary)
    return path


def test_with_one_robot_the_ledger_is_its_own_and_with_two_it_asks_which(tmp_path, capsys):
    one = store_with(tmp_path / "one.db", ["mock"])
    assert main(["ledger", "--db", str(one)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("mock: 1 execution (1 ended: 1 transferred)")
    assert "HeadYaw 40 C" in out

    two = store_with(tmp_path / "two.db", ["mock", "nao-7"])
    assert main(["ledger", "--db", str(two)]) == 0
    assert capsys.readouterr().out.strip() == (
        "robots with executions: mock, nao-7; choose one with --robot"
    )
    assert main(["ledger", "--db", str(two), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == ["mock", "nao-7"]
    assert main(["ledger", "--db", str(two), "--robot", "nao-7", "--json"]) == 0
    ledger = json.loads(capsys.readouterr().out)
    assert [e["peak_temperature"] for e in ledger["executions"]] == [41.0]
    assert main(["ledger", "--db", str(store_with(tmp_path / "none.db", []))]) == 0
    assert capsys.readouterr().out.strip().endswith("none.db: no executions stored")


def test_a_damaged_summary_reads_as_its_reason_and_hides_no_other_execution(tmp_path, capsys):
    path = store_with(tmp_path / "damaged.db", ["mock", "mock", "mock"])
    with sqlite3.connect(path) as db:
        db.execute("UPDATE executions SET summary = '{\"rms_error\": 0.0' WHERE id = 'x1'")
        db.execute("UPDATE executions SET summary = '{\"rms_error\": \"far\"}' WHERE id = 'x2'")
    assert main(["ledger", "--db", str(path), "--robot", "mock", "--json"]) == 0
    entries = json.loads(capsys.readouterr().out)["executions"]
    assert [(e["execution"], e["outcome"]) for e in entries] == [
        ("x0", "transferred"), ("x1", "transferred"), ("x2", "transferred")
    ]  # fmt: skip
    assert entries[0]["reason"] == "" and entries[0]["peak_temperature"] == 40.0
    assert entries[1]["reason"].startswith("stored summary unreadable: Expecting")
    assert entries[2]["reason"] == (
        "stored summary unreadable: execution x2 summary: field 'rms_error' must be a finite number"
    )
    assert entries[2]["peak_temperature"] is None
    with RunStore(path) as store:
        assert [x.reason[:25] for x in GateStore(store).executions("c0001-ab")] == [
            "", "stored summary unreadable", "stored summary unreadable"
        ]  # fmt: skip
