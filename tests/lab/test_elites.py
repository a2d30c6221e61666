"""``dualsim-lab elites``: a finished run's repertoire judged by its own gate, in a copy
of its store, the original left alone."""

from __future__ import annotations

import json
import time

import pytest
from served_run import lab_cli, listed_json

from evolver.gate.elites import chosen
from evolver.search.repertoire import Elite, build, offers_of
from evolver.store import RunStore
from lab.elites import copy_with_elites
from models.errors import InputError
from models.runconfig import RunConfig


def elite(name: str, fitness: float) -> Elite:
    return Elite(name, fitness, (0.0, 0.0, 0.0), (0, 0, 0))


def test_the_best_elites_at_or_above_the_threshold_are_chosen():
    elites = [elite("a", 900.0), elite("b", 600.0), elite("c", 500.0), elite("d", 100.0)]
    assert chosen(elites, 500.0, 10) == (elites[:3], 1)
    assert chosen(elites, 500.0, 2) == (elites[:2], 1)
    assert chosen(elites, 1000.0, 2) == ([], 4)


def test_elites_are_judged_in_a_copy_and_the_run_is_left_alone(tmp_path, served_run):
    db, _session, _ = served_run
    deadline = time.monotonic() + 180  # a finished run: its repertoire is whole

    def finished() -> bool:
        with RunStore(db) as store:
            return store.run().state == "finished"

    while not finished():
        assert time.monotonic() < deadline, "the served run did not finish in time"
        time.sleep(1)
    before = listed_json(db)
    with RunStore(db) as store:
        elites = build(offers_of(store)).elites
    known = {c["genome"] for c in before}
    # As many of the best as reach one that is not a candidate yet: one kick to judge.
    count = next(n for n, e in enumerate(elites, 1) if e.genome not in known)
    into = tmp_path / "elites.db"
    done = lab_cli("elites", "--db", str(db), "--into", str(into), "--elites", str(count), "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert listed_json(db) == before, "the original store is only read"
    with RunStore(into) as store:
        assert store.run().id == result["run"] and result["run"].startswith("grun-elites-")
    copy = {c["id"]: c for c in listed_json(into)}
    (added,) = result["added"]
    assert set(copy) == {c["id"] for c in before} | {added} and added.startswith("e")
    assert result["already_candidates"] == count - 1
    c = copy[added]
    assert c["genome"] == elites[count - 1].genome, "the best elites, best first"
    assert c["verdict"] and {v["speed"] for v in c["speeds"]} == {0.25, 0.3, 0.5, 1.0}
    assert any("elite of cell" in h["cause"] for h in c["history"])
    for row in result["speeds"]:
        validated = [
            c["id"]
            for c in copy.values()
            for v in c["speeds"]
            if v["speed"] == row["speed"] and v["verdict"] == "validated"
        ]
        assert row["elites"] == validated.count(added)
        assert row["candidates"] == len(validated) - validated.count(added)
    refused = lab_cli("elites", "--db", str(db), "--into", str(into))
    assert refused.returncode == 2 and "exists" in refused.stderr


def test_elites_of_a_run_still_evolving_or_without_elites_are_refused(tmp_path):
    config = RunConfig()
    with RunStore(tmp_path / "run.db") as store:
        store.create_run("r1", config.to_file_dict(), config.config_id(), {}, "set")
        with pytest.raises(InputError, match="is running, not finished"):
            copy_with_elites(store, tmp_path / "copy.db", 5, "tester")
        store.set_state("finished")
        with pytest.raises(InputError, match="no elite at or above"):
            copy_with_elites(store, tmp_path / "copy.db", 5, "tester")
    assert not (tmp_path / "copy.db").exists()
