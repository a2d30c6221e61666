"""dualsim-evolver end to end: real processes, real Zenoh, a real SQLite file."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from evolver.search.repertoire import build, offers_of
from evolver.store import RunStore, unpack_population
from models.motion import genome
from models.motion.seeds import shipped_seeds
from models.wire.keys import RUN_PROGRESS, RUN_STATUS
from models.wire.telemetry import Progress, Status

BIN = Path(sys.executable).parent
RUN_FILE = """
[run]
population = {population}
generations = {generations}
engine = "mujoco"
seed = {seed}
search = "{search}"

[sim]
episode_s = 1.5

[gate]
validator_workers = 0    # validation shares the MuJoCo workers of these MuJoCo runs
"""


def run_file(tmp_path: Path, population=12, generations=5, seed=1, search="ga") -> Path:
    path = tmp_path / f"run-{population}-{generations}-{seed}-{search}.toml"
    path.write_text(
        RUN_FILE.format(population=population, generations=generations, seed=seed, search=search)
    )
    return path


def evolver(db: Path, *args: str, endpoint: str, **popen) -> subprocess.Popen:
    cmd = [str(BIN / "dualsim-evolver"), "run", "--db", str(db), "-l", endpoint, *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def finish(proc: subprocess.Popen, timeout: float = 300) -> tuple[int, str]:
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def rows(db: Path, sql: str) -> list[tuple]:
    with sqlite3.connect(db) as con:
        return con.execute(sql).fetchall()


#: More of the run file's [gate]: every genome reaches the threshold, judged by one trial at 1.
EVERY_GENOME_ONE_TRIAL = "threshold = 0.0\ntrials = 1\nspeeds = [1.0]\nramp = [1.0]\n"


def finished_run(tmp_path: Path, endpoint: str, name: str, text: str) -> Path:
    """The store of the run file ``text``, evolved to its end by two local workers."""
    config = tmp_path / f"{name}.toml"
    config.write_text(text)
    db = tmp_path / f"{name}.db"
    code, err = finish(
        evolver(db, "--run-file", str(config), "--local-workers", "2", endpoint=endpoint)
    )
    assert code == 0, err
    return db


STATS = "SELECT generation, best, mean, worst, best_genome FROM generations ORDER BY generation"
LAST_POPULATION = "SELECT population FROM checkpoints ORDER BY generation DESC LIMIT 1"


@pytest.mark.world
def test_same_seed_same_run_and_another_seed_another(tmp_path, endpoint):
    dbs = []
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        db = tmp_path / f"{name}.db"
        proc = evolver(
            db,
            "--run-file",
            str(run_file(tmp_path, seed=seed)),
            "--local-workers",
            "2",
            endpoint=endpoint,
        )
        code, err = finish(proc)
        assert code == 0, err
        dbs.append(db)
    a, b, c = (rows(db, STATS) for db in dbs)
    assert len(a) == 5
    assert a == b
    assert a != c
    assert rows(dbs[0], LAST_POPULATION) == rows(dbs[1], LAST_POPULATION)


@pytest.mark.world
def test_elitism_keeps_the_best_and_the_cache_skips_repeats(tmp_path, endpoint):
    db = tmp_path / "e.db"
    code, err = finish(
        evolver(
            db,
            "--run-file",
            str(run_file(tmp_path, generations=6)),
            "--local-workers",
            "2",
            endpoint=endpoint,
        )
    )
    assert code == 0, err
    gens = rows(db, "SELECT best, evaluations, cached FROM generations ORDER BY generation")
    bests = [g[0] for g in gens]
    assert bests == sorted(bests)  # best of generation never decreases
    assert all(sim + cached == 12 for _, sim, cached in gens)
    assert all(cached >= 1 for _, _, cached in gens[1:])  # at least the elite is never re-run
    stored = rows(db, "SELECT COUNT(*) FROM evaluations")[0][0]
    assert stored == sum(sim for _, sim, _ in gens)  # every simulation stored once, none twice


@pytest.mark.world
@pytest.mark.parametrize("combine", ["mean", "min"])
def test_perturbed_trials_score_each_genome_over_the_runs_worlds(tmp_path, endpoint, combine):
    path = tmp_path / "robust.toml"
    path.write_text(
        RUN_FILE.format(population=8, generations=3, seed=2, search="ga").replace(
            "seed = 2", f'seed = 2\nperturbed_trials = 2\nworld_fitness = "{combine}"'
        )
    )
    db = tmp_path / "r.db"
    code, err = finish(
        evolver(db, "--run-file", str(path), "--local-workers", "2", endpoint=endpoint)
    )
    assert code == 0, err
    gens = rows(db, "SELECT best, best_genome, evaluations, cached FROM generations")
    assert all(sim + cached == 8 * 3 for _, _, sim, cached in gens)
    assert len(rows(db, "SELECT DISTINCT scenario_id FROM evaluations")) == 3
    for best, genome_hex, _, _ in gens:
        played = rows(db, f"SELECT episode FROM evaluations WHERE genome = '{genome_hex}'")
        fitness = [json.loads(e)["fitness"] for (e,) in played]
        assert len(fitness) == 3 and len(set(fitness)) > 1  # the worlds differ
        assert best == pytest.approx(sum(fitness) / 3 if combine == "mean" else min(fitness))


@pytest.mark.world
@pytest.mark.parametrize("search", ["ga", "map-elites"])
def test_kill_9_mid_generation_then_resume_equals_the_uninterrupted_run(tmp_path, endpoint, search):
    config = run_file(tmp_path, population=10, generations=4, seed=3, search=search)
    whole = tmp_path / "whole.db"
    code, err = finish(
        evolver(whole, "--run-file", str(config), "--local-workers", "2", endpoint=endpoint)
    )
    assert code == 0, err
    cut = tmp_path / "cut.db"
    proc = evolver(cut, "--run-file", str(config), "--local-workers", "2", endpoint=endpoint)
    deadline = time.monotonic() + 120
    # Kill once generation 2 is under way: some of its evaluations stored, the generation not.
    after_two = None
    while time.monotonic() < deadline:
        try:
            done = rows(cut, "SELECT COUNT(*), COALESCE(SUM(evaluations), 0) FROM generations")[0]
            stored = rows(cut, "SELECT COUNT(*) FROM evaluations")[0][0]
        except sqlite3.OperationalError:
            continue
        if done[0] == 2 and after_two is None:
            after_two = stored
        if after_two is not None and stored > after_two and done[0] == 2:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = rows(cut, "SELECT COUNT(*) FROM generations")[0][0]
    assert partial == 2, "the kill was meant to land inside generation 2"
    code, err = finish(evolver(cut, "--resume", "--local-workers", "2", endpoint=endpoint))
    assert code == 0, err
    assert rows(cut, STATS) == rows(whole, STATS)
    assert rows(cut, LAST_POPULATION) == rows(whole, LAST_POPULATION)


def test_progress_is_published_and_status_serves_late_joiners(
    tmp_path, endpoint, endpoint2, zsession
):
    # The test's session listens on `endpoint`; the evolver connects to it and listens on its own.
    got: list[Progress] = []
    first = threading.Event()

    def on_progress(sample: zenoh.Sample) -> None:
        got.append(Progress.decode(sample.payload.to_bytes()))
        first.set()

    subscriber = zsession.declare_subscriber(RUN_PROGRESS.wildcard(), on_progress)
    db = tmp_path / "z.db"
    proc = evolver(
        db,
        "--run-file",
        str(run_file(tmp_path, generations=8)),
        "--local-workers",
        "2",
        "--run-id",
        "zrun",
        "-e",
        endpoint,
        endpoint=endpoint2,
    )
    try:
        assert first.wait(120), "no progress message"
        deadline = time.monotonic() + 60
        while True:  # ask again until the pool shows both local workers (they start apart)
            replies = list(zsession.get(RUN_STATUS.build(run="zrun"), timeout=10))
            assert len(replies) == 1 and replies[0].ok is not None
            status = Status.decode(replies[0].ok.payload.to_bytes())
            alive = sum(w["alive"] for w in status.workers if w["role"] == "primary")
            if alive == 2 or time.monotonic() > deadline:
                break
        code, err = finish(proc)
    finally:
        subscriber.undeclare()
        if proc.poll() is None:
            proc.kill()
    assert code == 0, err
    assert status.run == "zrun" and status.state in ("running", "finished")
    assert status.history and status.history[0].generation == 0
    assert status.config["population"] == 12 and status.settings["episode_s"] == 1.5
    assert alive == 2
    assert [p.generation for p in got] == list(range(8))
    assert got[-1].best == max(p.best for p in got)
    stored = rows(db, "SELECT best, best_genome FROM generations ORDER BY generation")
    assert [(p.best, p.best_genome) for p in got] == stored


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[ga]\nmutation_rate = 1.5\n", "ga.mutation_rate: 1.5 is outside [0.0, 1.0]"),
        ("[ga]\nmutaton_rate = 0.1\n", "ga.mutaton_rate: unknown key"),
        ('[run]\npopulation = "many"\n', "run.population: must be an integer"),
        ("[sim]\ntimestep = 0.003\n", "must divide the control period"),
        ("[runn]\n", "runn: unknown section"),
    ],
)
@pytest.mark.world
def test_a_bad_run_file_is_refused_at_start_with_the_key(tmp_path, endpoint, text, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    db = tmp_path / "never.db"
    code, err = finish(evolver(db, "--run-file", str(path), endpoint=endpoint), timeout=60)
    assert code == 2
    assert expected in err and "Traceback" not in err
    assert not db.exists()


@pytest.mark.world
def test_resume_refuses_a_different_config_and_a_missing_run(tmp_path, endpoint):
    db = tmp_path / "r.db"
    code, err = finish(
        evolver(
            db,
            "--run-file",
            str(run_file(tmp_path, generations=2)),
            "--local-workers",
            "1",
            endpoint=endpoint,
        )
    )
    assert code == 0, err
    code, err = finish(evolver(db, "--resume", "--population", "30", endpoint=endpoint))
    assert code == 2 and "population = 30 (the database has 12)" in err
    code, err = finish(evolver(tmp_path / "none.db", "--resume", endpoint=endpoint))
    assert code == 2 and "no such file to resume" in err
    code, err = finish(evolver(db, "--run-file", str(run_file(tmp_path)), endpoint=endpoint))
    assert code == 2 and "already holds run" in err


@pytest.mark.world
def test_resume_refuses_a_run_begun_in_other_physics(tmp_path, endpoint):
    """A run begun by a dualsim whose engine settings or evolution worlds differ (as an
    older version stored them) is not continued in this one's: it would not be the run
    it began as. A store from before the worlds were kept is checked by its settings; and
    one stopped after its last generation was stored, before it was marked finished, ends
    finished without playing a generation again."""
    db = tmp_path / "old.db"
    code, err = finish(
        evolver(db, "--run-file", str(run_file(tmp_path, generations=2)), endpoint=endpoint)
    )
    assert code == 0, err
    (settings_id,) = rows(db, "SELECT settings_id FROM run")[0]
    assert json.loads(rows(db, "SELECT value FROM meta WHERE key='evolution_worlds'")[0][0])
    with sqlite3.connect(db) as con:
        con.execute("UPDATE run SET state = 'running', settings_id = '0ld'")
        con.execute("UPDATE meta SET value = '[\"w-older\"]' WHERE key = 'evolution_worlds'")
    code, err = finish(evolver(db, "--resume", endpoint=endpoint))
    assert code == 2 and "Traceback" not in err, err
    assert "physics differ" in err and "settings (id 0ld there" in err
    assert "evolution's worlds (1 of 1 differ)" in err
    with sqlite3.connect(db) as con:
        con.execute("UPDATE run SET settings_id = ?", (settings_id,))
        con.execute("DELETE FROM meta WHERE key = 'evolution_worlds'")
    before = rows(db, STATS), rows(db, "SELECT COUNT(*) FROM evaluations")
    code, err = finish(evolver(db, "--resume", "--local-workers", "1", endpoint=endpoint))
    assert code == 0, err
    assert "all 2 generations are stored" in err
    assert rows(db, "SELECT state FROM run") == [("finished",)]
    assert (rows(db, STATS), rows(db, "SELECT COUNT(*) FROM evaluations")) == before


@pytest.mark.world
def test_report_json_matches_the_store(tmp_path, endpoint):
    db = tmp_path / "rep.db"
    code, err = finish(
        evolver(
            db,
            "--run-file",
            str(run_file(tmp_path, generations=3)),
            "--local-workers",
            "2",
            endpoint=endpoint,
        )
    )
    assert code == 0, err
    proc = subprocess.run(
        [sys.executable, "-m", "lab.cli", "report", "--db", str(db), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["state"] == "finished"
    assert report["config"]["population"] == 12
    assert [(g["generation"], g["best"], g["best_genome"]) for g in report["generations"]] == rows(
        db, "SELECT generation, best, best_genome FROM generations ORDER BY generation"
    )
    assert report["best"]["fitness"] == max(g["best"] for g in report["generations"])
    missing = subprocess.run(
        [sys.executable, "-m", "lab.cli", "report", "--db", str(tmp_path / "no.db")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert missing.returncode == 2 and "no such file" in missing.stderr


def _has_run(db: Path) -> bool:
    try:
        return db.exists() and rows(db, "SELECT COUNT(*) FROM run")[0][0] > 0
    except sqlite3.OperationalError:  # the first evolver is still creating the tables
        return False


@pytest.mark.world
def test_a_second_evolver_on_the_same_store_is_refused(tmp_path, endpoint, endpoint2):
    db = tmp_path / "one.db"
    first = evolver(
        db,
        "--run-file",
        str(run_file(tmp_path, generations=30)),
        "--local-workers",
        "1",
        endpoint=endpoint,
    )
    try:
        deadline = time.monotonic() + 60
        while not _has_run(db):
            assert time.monotonic() < deadline, "the first evolver never created its run"
            time.sleep(0.05)
        code, err = finish(evolver(db, "--resume", endpoint=endpoint2), timeout=60)
        assert code == 2
        assert f"{db} is in use by another evolver (pid {first.pid})" in err
    finally:
        first.kill()
        first.wait()
    # The kernel released the lock with the killed process: --resume now proceeds (it
    # stores a generation more; the rest of the run is not this test's).
    before = rows(db, "SELECT COUNT(*) FROM generations")[0][0]
    resumed = evolver(db, "--resume", "--local-workers", "1", endpoint=endpoint2)
    deadline = time.monotonic() + 120
    while rows(db, "SELECT COUNT(*) FROM generations")[0][0] <= before:
        assert resumed.poll() is None, resumed.communicate()[1][-2000:]
        assert time.monotonic() < deadline, "the resumed run stored no generation"
        time.sleep(0.05)
    resumed.send_signal(signal.SIGTERM)
    code, err = finish(resumed)
    assert code == 0, err


@pytest.mark.world
def test_seeds_open_generation_0_and_each_that_reaches_the_threshold_is_a_candidate(
    tmp_path, endpoint
):
    seeds = shipped_seeds("demo").genomes[:2]
    text = RUN_FILE.format(population=6, generations=1, seed=3, search="ga").replace(
        "[sim]", "seeds = [" + ", ".join(f'"{g}"' for g in seeds) + "]\n\n[sim]"
    )
    db = finished_run(tmp_path, endpoint, "seeded", text + "elites = 0\n" + EVERY_GENOME_ONE_TRIAL)

    with sqlite3.connect(db) as con:
        population, fitness = con.execute(
            "SELECT population, fitness FROM checkpoints WHERE generation = 0"
        ).fetchone()
        candidates = dict(con.execute("SELECT genome, fitness FROM candidates").fetchall())
    first = unpack_population(population)
    assert [genome.to_hex(first[i]) for i in range(2)] == list(seeds)
    scores = np.frombuffer(fitness, dtype="<f8")
    for i, seed in enumerate(seeds):  # threshold 0: every seed is a candidate, at its fitness
        assert candidates[seed] == pytest.approx(scores[i])


@pytest.mark.world
def test_when_evolution_ends_the_repertoires_best_elites_are_validated_as_candidates(
    tmp_path, endpoint
):
    text = RUN_FILE.format(population=8, generations=3, seed=5, search="ga")
    db = finished_run(tmp_path, endpoint, "elites", text + "elites = 4\n" + EVERY_GENOME_ONE_TRIAL)
    candidates = rows(db, "SELECT id, genome, state FROM candidates")
    with RunStore(db) as store:
        best = [e.genome for e in build(offers_of(store)).elites[:4]]
    elites = [(cid, g) for cid, g, _ in candidates if cid.startswith("e")]
    assert elites, "no elite became a candidate"
    assert {g for _, g in elites} <= set(best)
    assert set(best) <= {g for _, g, _ in candidates}  # each, or already a generation's best
    assert all(state not in ("evolved", "validating") for _, _, state in candidates), candidates
    causes = rows(db, "SELECT cause FROM transitions WHERE candidate LIKE 'e%' AND from_state = ''")
    assert all(cause.startswith("elite of cell (") for (cause,) in causes)

    # Served again, the finished run offers the same elites: none is added twice.
    served = evolver(db, "--resume", "--serve", "--local-workers", "0", endpoint=endpoint)
    try:
        assert served.stderr is not None
        for line in served.stderr:
            if "repertoire:" in line:
                assert f"0 new candidates of {len(best)} elites" in line, line
                break
        else:
            pytest.fail("the served run never offered its elites")
    finally:
        served.send_signal(signal.SIGTERM)
        served.communicate(timeout=60)
    assert rows(db, "SELECT id, genome, state FROM candidates") == candidates
