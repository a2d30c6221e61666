"""``dualsim-lab rejudge``: a finished run's candidates judged again under another gate,
in a copy of its store, the original left alone."""

from __future__ import annotations

import json
import time

import pytest
from served_run import RUN, lab_cli, listed_json

from evolver.store import RunStore
from lab.rejudge import copy_for
from models.errors import InputError
from models.runconfig import RunConfig


def test_a_rejudge_judges_a_copy_under_another_gate_and_leaves_the_run_alone(tmp_path, served_run):
    db, _session, _ = served_run
    into = tmp_path / "rejudged.db"
    deadline = time.monotonic() + 180  # a rejudge takes a finished run, all judged

    def finished() -> bool:
        with RunStore(db) as store:
            return store.run().state == "finished"

    while not (finished() and all(c["verdict"] for c in listed_json(db))):
        assert time.monotonic() < deadline, "the served run did not finish in time"
        time.sleep(1)
    other = tmp_path / "other.toml"
    other.write_text(RUN.replace("population = 10", "population = 12"))
    refused = lab_cli("rejudge", "--db", str(db), "--run-file", str(other), "--into", str(into))
    assert refused.returncode == 2 and "run.population = 12" in refused.stderr
    same = tmp_path / "same.toml"
    same.write_text(RUN)
    refused = lab_cli("rejudge", "--db", str(db), "--run-file", str(same), "--into", str(into))
    assert refused.returncode == 2 and "nothing to rejudge" in refused.stderr
    assert not into.exists()

    fewer = tmp_path / "fewer.toml"  # two of the run's four speeds
    fewer.write_text(RUN.replace("0.25, 0.3, 0.5, 1.0", "0.25, 1.0"))
    nowhere = tmp_path / "no" / "x.db"
    refused = lab_cli("rejudge", "--db", str(db), "--run-file", str(fewer), "--into", str(nowhere))
    assert refused.returncode == 2 and f"{nowhere.parent}: no such folder" in refused.stderr
    done = lab_cli(
        "rejudge", "--db", str(db), "--run-file", str(fewer), "--into", str(into), "--json"
    )
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    with RunStore(into) as store:  # a run of its own, to be served beside the original
        assert store.run().id == result["run"] and result["run"].startswith("grun-rejudged-")
    assert result["gate_changes"] == [
        "gate.ramp = [0.25, 1.0] (the database has [0.25, 0.3, 0.5, 1.0])",
        "gate.speeds = [0.25, 1.0] (the database has [0.25, 0.3, 0.5, 1.0])",
    ]
    original = {c["id"]: c for c in listed_json(db)}
    copy = listed_json(into)
    assert copy and {c["id"] for c in copy} <= set(original)
    for c in copy:
        mine = {v["speed"]: v["verdict"] for v in c["speeds"]}
        theirs = {v["speed"]: v["verdict"] for v in original[c["id"]]["speeds"]}
        assert sorted(mine) == [0.25, 1.0] and sorted(theirs) == [0.25, 0.3, 0.5, 1.0]
        assert mine == {s: theirs[s] for s in mine}  # the same plays give the same verdicts
        assert {t["speed"] for t in c["trials"]} == {0.25, 1.0}
        assert "rejudged under another [gate]" in {h["cause"] for h in c["history"]}
        assert c["executions"] == original[c["id"]]["executions"]
    after = {s["speed"]: s["after"] for s in result["speeds"]}
    assert after == {
        **{speed: sum({"speed": speed, "verdict": "validated"}.items() <= v.items()
                      for c in copy for v in c["speeds"])
           for speed in (0.25, 1.0)},
        0.3: None,  # the new gate does not judge them
        0.5: None,
    }  # fmt: skip
    refused = lab_cli("rejudge", "--db", str(db), "--run-file", str(fewer), "--into", str(into))
    assert refused.returncode == 2 and "exists" in refused.stderr


def test_a_rejudge_refuses_a_run_still_evolving_or_without_candidates(tmp_path):
    config = RunConfig()
    other = RunConfig.from_dict({"gate": {"trials": 2}})
    with RunStore(tmp_path / "run.db") as store:
        store.create_run("r1", config.to_file_dict(), config.config_id(), {}, "set")
        with pytest.raises(InputError, match="is running, not finished"):
            copy_for(store, tmp_path / "copy.db", other, "tester")
        store.set_state("finished")
        with pytest.raises(InputError, match="has no candidates"):
            copy_for(store, tmp_path / "copy.db", other, "tester")
    assert not (tmp_path / "copy.db").exists()
