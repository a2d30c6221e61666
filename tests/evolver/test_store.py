"""evolver.store: the run's SQLite file (run, generations, checkpoints, evaluations, audit).

Every store lives in pytest's tmp_path. Expected values are the inputs written; a few
checks read the file with sqlite3 directly, independently of the store's own readers.
"""

from __future__ import annotations

import json
import sqlite3
import threading

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from evolver.store import (
    SCHEMA_VERSION,
    EvalKey,
    RunStore,
    pack_population,
    unpack_population,
)
from models.errors import InputError
from models.task.episode import Episode
from models.wire.telemetry import GenerationStats

N_BITS = 416
FAST = settings(max_examples=40, deadline=None, database=None)

CONFIG = {"seed": 3, "population": 8, "ga": {"mutation_rate": 0.01}, "sim": {}}
SETTINGS = {"engine": "bullet", "timestep": 0.005, "solver_iterations": 20}


def episode(fitness: float = 500.0, engine: str = "bullet", fell: bool = False) -> Episode:
    return Episode(
        engine=engine,
        fitness=fitness,
        upright_time=5.0 if not fell else 1.25,
        fell=fell,
        fall_cause="" if not fell else "tilt",
        ball_dx=0.125,
        ball_dy=-0.03125,
        max_tilt=12.5,
        steps=500,
        wall_s=0.25,
    )


def key(i: int, engine: str = "bullet") -> EvalKey:
    return EvalKey(f"{i:064x}", engine, "settings0123abcd", "scenario00000000")


def pop(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 2, (n, N_BITS), dtype=np.uint8)


def stats(g: int, **over) -> GenerationStats:
    s = {
        "generation": g,
        "best": 812.5 + g,
        "mean": 400.25,
        "worst": 10.0,
        "best_genome": "ab" * 52,
        "evaluations": 120,
        "cached": 3,
        "wall_s": 12.5,
        "workers": 2,
    }
    s.update(over)
    return GenerationStats(**s)


@pytest.fixture
def store(tmp_path):
    s = RunStore(tmp_path / "run.sqlite")
    yield s
    s.close()


# --- population packing ----------------------------------------------------------------------


@FAST
@given(
    hnp.arrays(np.uint8, st.tuples(st.integers(1, 30), st.just(N_BITS)), elements=st.integers(0, 1))
)
def test_pack_unpack_population_round_trip(population):
    blob = pack_population(population)
    assert isinstance(blob, bytes)
    assert len(blob) == population.shape[0] * N_BITS // 8  # one bit per gene bit
    back = unpack_population(blob)
    assert back.shape == population.shape
    assert np.array_equal(back, population)


def test_pack_population_is_most_significant_bit_first():
    p = np.zeros((1, N_BITS), np.uint8)
    p[0, 0] = 1  # first bit -> 0x80 of the first byte
    p[0, 15] = 1  # 16th bit -> 0x01 of the second byte
    blob = pack_population(p)
    assert blob[:2] == b"\x80\x01"
    assert blob[2:] == bytes(N_BITS // 8 - 2)


# --- the run ---------------------------------------------------------------------------------


def test_an_empty_store_has_no_run_and_no_checkpoint(store):
    assert store.run() is None
    assert store.latest_checkpoint() is None
    assert store.generations() == []
    assert store.count_evaluations() == 0
    with pytest.raises(InputError, match="generation 0"):
        store.checkpoint_fitness(0)


def test_create_run_then_run_returns_the_same_config(store):
    store.create_run("run-1", CONFIG, "cfg0123456789abc", SETTINGS, "set0123456789abc")
    rec = store.run()
    assert rec is not None
    assert rec.id == "run-1"
    assert rec.config == CONFIG
    assert rec.config_id == "cfg0123456789abc"
    assert rec.settings == SETTINGS
    assert rec.settings_id == "set0123456789abc"
    assert rec.state == "running"


def test_a_second_create_run_is_refused_and_keeps_the_first(store):
    store.create_run("run-1", CONFIG, "cfg1", SETTINGS, "set1")
    with pytest.raises(InputError, match="already holds a run"):
        store.create_run("run-2", {"other": 1}, "cfg2", SETTINGS, "set2")
    assert store.run().id == "run-1"
    assert store.run().config == CONFIG
    events = [e["event"] for e in store.audit_log()]
    assert events == ["run.created"]


def test_audit_log_records_run_created_and_state_changes(store):
    store.create_run("run-7", CONFIG, "cfg7", SETTINGS, "set7")
    store.set_state("finished")
    store.audit("operator", "gate.approved", {"candidate": "c1"})
    log = store.audit_log()
    assert [(e["actor"], e["event"]) for e in log] == [
        ("evolver", "run.created"),
        ("evolver", "run.finished"),
        ("operator", "gate.approved"),
    ]
    assert log[0]["detail"] == {"run": "run-7", "config_id": "cfg7"}
    assert log[2]["detail"] == {"candidate": "c1"}
    assert all(isinstance(e["time"], float) for e in log)
    assert log[0]["time"] <= log[1]["time"] <= log[2]["time"]
    assert store.run().state == "finished"


# --- checkpoints and generations -------------------------------------------------------------


def test_checkpoint_round_trip_with_a_pcg64_generator_state(store):
    rng = np.random.default_rng(987654321)
    rng.random(17)  # advance it somewhere arbitrary
    population = pop(12, 1)
    state = rng.bit_generator.state
    assert state["bit_generator"] == "PCG64"
    store.save_checkpoint(0, population, state)
    expected = rng.random(10)

    cp = store.latest_checkpoint()
    assert cp.generation == 0
    assert np.array_equal(cp.population, population)
    assert cp.rng_state == state  # 128-bit integers survive
    restored = np.random.default_rng(0)
    restored.bit_generator.state = cp.rng_state
    assert np.array_equal(restored.random(10), expected)


def test_latest_checkpoint_is_the_highest_generation(store):
    for g in (0, 2, 1):
        store.save_checkpoint(g, pop(4, g), {"g": g})
    cp = store.latest_checkpoint()
    assert cp.generation == 2
    assert np.array_equal(cp.population, pop(4, 2))
    assert cp.rng_state == {"g": 2}


def test_finish_generation_writes_stats_fitness_and_next_checkpoint(store, tmp_path):
    p0, p1 = pop(6, 10), pop(6, 11)
    store.save_checkpoint(0, p0, {"s": 0})
    fitness = np.array([1.5, -2.0, 500.0, 3000.25, 0.0, 7.0])
    store.finish_generation(stats(0), fitness, p1, {"s": 1})

    gens = store.generations()
    assert len(gens) == 1
    row = gens[0]
    for name, value in stats(0).to_dict().items():
        if name != "finished":
            assert getattr(row, name) == value, name
    assert isinstance(row.finished, float) and row.finished > 0

    pop0, fit0 = store.checkpoint_fitness(0)
    assert np.array_equal(pop0, p0)
    assert np.array_equal(fit0, fitness)
    cp = store.latest_checkpoint()
    assert cp.generation == 1
    assert np.array_equal(cp.population, p1)
    assert cp.rng_state == {"s": 1}
    pop1, fit1 = store.checkpoint_fitness(1)
    assert np.array_equal(pop1, p1)
    assert fit1 is None  # not evaluated yet


def test_finish_generation_without_a_next_population_adds_no_checkpoint(store):
    store.save_checkpoint(4, pop(3, 4), {"s": 4})
    store.finish_generation(stats(4), np.array([1.0, 2.0, 3.0]), None, {"s": 5})
    assert store.latest_checkpoint().generation == 4
    assert [g.generation for g in store.generations()] == [4]


def test_finish_generation_is_all_or_nothing(store):
    store.save_checkpoint(0, pop(4, 0), {"s": 0})
    bad_next = np.zeros(N_BITS, np.uint8)  # 1-D: cannot be packed by rows
    with pytest.raises(Exception):  # noqa: B017 - whatever the failure, nothing is written
        store.finish_generation(stats(0), np.arange(4.0), bad_next, {"s": 1})
    assert store.generations() == []
    assert store.checkpoint_fitness(0)[1] is None
    assert store.latest_checkpoint().generation == 0
    # The store is still usable after the rollback.
    store.finish_generation(stats(0), np.arange(4.0), pop(4, 1), {"s": 1})
    assert len(store.generations()) == 1


def test_generations_come_in_order(store):
    order = [3, 0, 2, 1, 4]
    for g in order:
        store.save_checkpoint(g, pop(2, g), {})
        store.finish_generation(stats(g, best=float(10 * g)), np.array([0.0, 1.0]), None, {})
    gens = store.generations()
    assert [g.generation for g in gens] == [0, 1, 2, 3, 4]
    assert [g.best for g in gens] == [0.0, 10.0, 20.0, 30.0, 40.0]


# --- evaluations and the cache ---------------------------------------------------------------


def test_put_evaluations_then_cached_returns_each_episode(store):
    rows = [
        (key(1), "0" * 104, episode(500.0), "w1"),
        (key(2), None, episode(1234.5, fell=True), "w2"),
        (key(3, "mujoco"), "f" * 104, episode(42.0, engine="mujoco"), "w1"),
    ]
    assert store.put_evaluations(rows) == 3
    assert store.count_evaluations() == 3
    got = store.cached([key(1), key(2), key(3, "mujoco")])
    assert got == {key(1): rows[0][2], key(2): rows[1][2], key(3, "mujoco"): rows[2][2]}
    assert all(isinstance(v, Episode) for v in got.values())


def test_put_evaluations_keeps_the_first_of_an_existing_key(store):
    assert store.put_evaluations([(key(1), None, episode(100.0), "w1")]) == 1
    added = store.put_evaluations(
        [
            (key(1), None, episode(999.0), "w2"),  # repeat: ignored
            (key(2), None, episode(200.0), "w2"),
            (key(3), None, episode(300.0), "w2"),
        ]
    )
    assert added == 2
    assert store.count_evaluations() == 3
    assert store.cached([key(1)])[key(1)].fitness == 100.0
    assert store.put_evaluations([(key(2), None, episode(1.0), "w3")]) == 0
    assert store.put_evaluations([]) == 0


def test_each_key_field_separates_cache_entries(store):
    base = key(5)
    variants = [
        base,
        EvalKey(base.motion_hash, "mujoco", base.settings_id, base.scenario_id),
        EvalKey(base.motion_hash, base.engine, "othersettings", base.scenario_id),
        EvalKey(base.motion_hash, base.engine, base.settings_id, "otherscenario"),
        EvalKey("e" * 64, base.engine, base.settings_id, base.scenario_id),
    ]
    rows = [(k, None, episode(float(i)), "w") for i, k in enumerate(variants)]
    assert store.put_evaluations(rows) == len(variants)
    got = store.cached(variants)
    assert [got[k].fitness for k in variants] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_cached_of_unknown_keys_returns_nothing(store):
    store.put_evaluations([(key(1), None, episode(), "w")])
    assert store.cached([key(2), key(3)]) == {}
    assert store.cached([]) == {}
    assert set(store.cached([key(2), key(1)])) == {key(1)}


def test_evaluations_row_holds_genome_and_worker(store, tmp_path):
    store.put_evaluations([(key(9), "c" * 104, episode(), "worker-a")])
    db = sqlite3.connect(tmp_path / "run.sqlite")
    try:
        genome, worker, ep = db.execute(
            "SELECT genome, worker, episode FROM evaluations WHERE motion_hash = ?",
            (key(9).motion_hash,),
        ).fetchone()
    finally:
        db.close()
    assert genome == "c" * 104
    assert worker == "worker-a"
    assert json.loads(ep) == episode().to_dict()


def test_concurrent_writers_share_the_store(store):
    def work(t: int) -> None:
        for i in range(25):
            store.put_evaluations([(key(1000 * t + i), None, episode(float(i)), f"w{t}")])
            store.cached([key(1000 * t + i)])

    threads = [threading.Thread(target=work, args=(t,)) for t in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert store.count_evaluations() == 100


# --- bad files and reopening -----------------------------------------------------------------


def test_a_file_that_is_not_sqlite_is_refused(tmp_path):
    path = tmp_path / "garbage.sqlite"
    path.write_bytes(np.random.default_rng(0).bytes(8192))
    with pytest.raises(InputError, match=r"garbage\.sqlite"):
        RunStore(path)


def test_a_text_file_is_refused(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("this is not a database\n" * 100)
    with pytest.raises(InputError):
        RunStore(path)


def test_a_store_of_another_schema_version_is_refused(tmp_path):
    path = tmp_path / "future.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    db.execute("INSERT INTO meta VALUES ('schema', '99')")
    db.commit()
    db.close()
    assert SCHEMA_VERSION != "99"
    with pytest.raises(InputError, match="99"):
        RunStore(path)


def test_a_store_changed_to_another_schema_version_is_refused(tmp_path):
    path = tmp_path / "run.sqlite"
    RunStore(path).close()
    db = sqlite3.connect(path)
    assert db.execute("SELECT value FROM meta WHERE key='schema'").fetchone() == (SCHEMA_VERSION,)
    db.execute("UPDATE meta SET value='99' WHERE key='schema'")
    db.commit()
    db.close()
    with pytest.raises(InputError):
        RunStore(path)


def test_data_survives_close_and_reopen(tmp_path):
    path = tmp_path / "run.sqlite"
    p0 = pop(5, 20)
    rng = np.random.default_rng(5)
    with RunStore(path) as s:
        s.create_run("run-x", CONFIG, "cfgx", SETTINGS, "setx")
        s.save_checkpoint(0, p0, rng.bit_generator.state)
        s.finish_generation(stats(0), np.arange(5.0), pop(5, 21), {"next": True})
        s.put_evaluations([(key(1), "1" * 104, episode(77.0), "w")])
    with RunStore(path) as s:
        assert s.run().id == "run-x"
        assert s.run().config == CONFIG
        assert [g.generation for g in s.generations()] == [0]
        assert s.latest_checkpoint().generation == 1
        assert np.array_equal(s.latest_checkpoint().population, pop(5, 21))
        got_pop, got_fit = s.checkpoint_fitness(0)
        assert np.array_equal(got_pop, p0)
        assert np.array_equal(got_fit, np.arange(5.0))
        assert s.cached([key(1)])[key(1)] == episode(77.0)
        assert [e["event"] for e in s.audit_log()] == ["run.created"]
        with pytest.raises(InputError):
            s.create_run("run-y", CONFIG, "cfgy", SETTINGS, "sety")
