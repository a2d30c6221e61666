"""The run store: one SQLite file (WAL) per run, written only by the evolver.

Tables: ``run`` (id, config, engine settings), ``generations`` (statistics),
``checkpoints`` (each generation's population and the Generator state that
produced the next), ``evaluations`` (every episode, keyed by motion content
hash + engine + settings id + scenario id, which doubles as the cache so no
motion is simulated twice), and ``audit``. Every write is one transaction, so
a kill at any moment leaves the file consistent. Other modules keep their tables in
the same file (the gate's, the predictor's) through :meth:`RunStore.transaction` and
:meth:`RunStore.snapshot`, never the connection itself.
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import astuple, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from evolver.store_access import Transaction
from models.errors import InputError
from models.motion.genome import N_BITS
from models.task.episode import Episode
from models.vocab import RunState
from models.wire.telemetry import GenerationStats

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS run (
    id TEXT PRIMARY KEY, created REAL NOT NULL, config TEXT NOT NULL, config_id TEXT NOT NULL,
    settings TEXT NOT NULL, settings_id TEXT NOT NULL, state TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS generations (
    generation INTEGER PRIMARY KEY, best REAL NOT NULL, mean REAL NOT NULL, worst REAL NOT NULL,
    best_genome TEXT NOT NULL, evaluations INTEGER NOT NULL, cached INTEGER NOT NULL,
    wall_s REAL NOT NULL, workers INTEGER NOT NULL, finished REAL NOT NULL);
CREATE TABLE IF NOT EXISTS checkpoints (
    generation INTEGER PRIMARY KEY, population BLOB NOT NULL, fitness BLOB,
    rng_state TEXT NOT NULL, saved REAL NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    motion_hash TEXT NOT NULL, engine TEXT NOT NULL, settings_id TEXT NOT NULL,
    scenario_id TEXT NOT NULL, genome TEXT, episode TEXT NOT NULL, worker TEXT,
    created REAL NOT NULL,
    PRIMARY KEY (motion_hash, engine, settings_id, scenario_id));
CREATE TABLE IF NOT EXISTS audit (
    id INTEGER PRIMARY KEY AUTOINCREMENT, time REAL NOT NULL, actor TEXT NOT NULL,
    event TEXT NOT NULL, detail TEXT NOT NULL);
"""
SCHEMA_VERSION = "1"
_GENERATION_COLUMNS = ", ".join(f.name for f in fields(GenerationStats))


@dataclass(frozen=True)
class RunRecord:
    id: str
    config: dict[str, Any]
    config_id: str
    settings: dict[str, Any]
    settings_id: str
    state: str


@dataclass(frozen=True)
class Checkpoint:
    generation: int
    population: np.ndarray
    rng_state: dict[str, Any]


@dataclass(frozen=True)
class EvalKey:
    motion_hash: str
    engine: str
    settings_id: str
    scenario_id: str


def pack_population(population: np.ndarray) -> bytes:
    return np.packbits(population.astype(np.uint8), axis=1).tobytes()


def unpack_population(blob: bytes) -> np.ndarray:
    rows = np.frombuffer(blob, dtype=np.uint8).reshape(-1, N_BITS // 8)
    return np.unpackbits(rows, axis=1)


class RunStore:
    """Thread-safe: the pool's threads and the main loop share one connection under a lock."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
        try:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute("PRAGMA busy_timeout=5000")
            self._db.executescript(SCHEMA)  # no write (nor write lock) if the tables exist
            with self.snapshot() as db:
                row = db.execute("SELECT value FROM meta WHERE key='schema'").fetchone()
            if row is None:
                with self.transaction() as db:
                    db.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (SCHEMA_VERSION,))
        except sqlite3.DatabaseError as exc:
            self._db.close()
            raise InputError(f"{self.path}: not a usable SQLite database ({exc})") from None
        if row is not None and row[0] != SCHEMA_VERSION:
            self._db.close()
            raise InputError(
                f"{self.path}: store schema {row[0]}, this dualsim reads {SCHEMA_VERSION}"
            )

    def transaction(self) -> Transaction:
        """A write transaction, ``with store.transaction() as db: db.execute(...)``: all
        of it or none, with SQLite's write lock from its start (BEGIN IMMEDIATE). For this
        class and the tables other modules keep in the store (the gate's, the
        predictor's); StoreBusy if another process holds the lock past the timeout."""
        return Transaction(self._db, self._lock, "BEGIN IMMEDIATE", self.path)

    def snapshot(self) -> Transaction:
        """A read transaction (BEGIN DEFERRED), used as :meth:`transaction` is: one
        consistent snapshot without SQLite's write lock, so a reader never waits for a
        writer (WAL) nor holds one up. A statement that writes (CREATE TABLE IF NOT
        EXISTS of a table not there yet) takes the lock then."""
        return Transaction(self._db, self._lock, "BEGIN", self.path)

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- the run ---------------------------------------------------------------

    def run(self) -> RunRecord | None:
        with self.snapshot() as db:
            row = db.execute(
                "SELECT id, config, config_id, settings, settings_id, state FROM run"
            ).fetchone()
        if row is None:
            return None
        return RunRecord(row[0], json.loads(row[1]), row[2], json.loads(row[3]), row[4], row[5])

    def create_run(
        self,
        run_id: str,
        config: dict,
        config_id: str,
        settings: dict,
        settings_id: str,
        worlds: Sequence[str] = (),
    ) -> None:
        """``worlds``: the scenario ids evolution plays every genome in, kept so that a
        resume can tell whether this dualsim would go on in the same worlds."""
        with self.transaction() as db:
            if db.execute("SELECT COUNT(*) FROM run").fetchone()[0]:
                raise InputError(f"{self.path} already holds a run")
            db.execute(
                "INSERT INTO run VALUES (?, ?, ?, ?, ?, ?, ?)",
                (
                    run_id,
                    time.time(),
                    json.dumps(config),
                    config_id,
                    json.dumps(settings),
                    settings_id,
                    RunState.RUNNING,
                ),
            )
            db.execute(
                "INSERT OR REPLACE INTO meta VALUES ('evolution_worlds', ?)",
                (json.dumps(list(worlds)),),
            )
            _audit(db, "evolver", "run.created", {"run": run_id, "config_id": config_id})

    def evolution_worlds(self) -> list[str] | None:
        """The scenario ids the run's evolution began in (None: a store from before they
        were kept)."""
        with self.snapshot() as db:
            row = db.execute("SELECT value FROM meta WHERE key='evolution_worlds'").fetchone()
        return None if row is None else list(json.loads(row[0]))

    def set_state(self, state: str) -> None:
        with self.transaction() as db:
            db.execute("UPDATE run SET state = ?", (state,))
            _audit(db, "evolver", f"run.{state}", {})

    def copy_to(self, path: Path) -> None:
        """A consistent copy of the whole store at ``path`` (SQLite's backup, safe while an
        evolver writes), written beside it and renamed: a crash leaves no half copy."""
        if path.exists():
            raise InputError(f"{path} exists: give a new file for the copy")
        if not path.parent.is_dir():
            raise InputError(f"{path.parent}: no such folder for the copy")
        part = path.with_name(path.name + ".part")
        part.unlink(missing_ok=True)
        try:
            copy = sqlite3.connect(part)
            try:
                with self._lock:
                    self._db.backup(copy)
            finally:
                copy.close()
            os.replace(part, path)
        except (OSError, sqlite3.Error) as exc:
            part.unlink(missing_ok=True)
            raise InputError(f"{path}: cannot write the copy ({exc})") from None

    def replace_run(self, run_id: str, config: dict, config_id: str, actor: str, why: dict) -> None:
        """Give the run another id and config (a copy re-judged under another gate: its own
        id, so that it and the original can be served at once)."""
        with self.transaction() as db:
            old = db.execute("SELECT id FROM run").fetchone()
            db.execute(
                "UPDATE run SET id = ?, config = ?, config_id = ?",
                (run_id, json.dumps(config), config_id),
            )
            detail = {"run": run_id, "was": old[0] if old else None, "config_id": config_id}
            _audit(db, actor, "run.replaced", detail | why)

    # --- generations and checkpoints ---------------------------------------------

    def save_checkpoint(
        self, generation: int, population: np.ndarray, rng_state: Mapping[str, Any]
    ) -> None:
        with self.transaction() as db:
            _put_checkpoint(db, generation, population, rng_state)

    def finish_generation(
        self,
        stats: GenerationStats,
        fitness: np.ndarray,
        next_population: np.ndarray | None,
        rng_state: Mapping[str, Any],
    ) -> GenerationStats:
        """The generation's statistics, its fitness and the next checkpoint: all or nothing.
        Returns the statistics as stored (with the time they were)."""
        g = stats.generation
        stats = replace(stats, finished=time.time())
        with self.transaction() as db:
            db.execute(
                f"INSERT INTO generations ({_GENERATION_COLUMNS}) VALUES (?,?,?,?,?,?,?,?,?,?)",
                astuple(stats),
            )
            db.execute(
                "UPDATE checkpoints SET fitness = ? WHERE generation = ?",
                (np.asarray(fitness, dtype="<f8").tobytes(), g),
            )
            if next_population is not None:
                _put_checkpoint(db, g + 1, next_population, rng_state)
        return stats

    def latest_checkpoint(self) -> Checkpoint | None:
        with self.snapshot() as db:
            row = db.execute(
                "SELECT generation, population, rng_state FROM checkpoints"
                " ORDER BY generation DESC LIMIT 1"
            ).fetchone()
        if row is None:
            return None
        return Checkpoint(row[0], unpack_population(row[1]), json.loads(row[2]))

    def checkpoint_fitness(self, generation: int) -> tuple[np.ndarray, np.ndarray | None]:
        with self.snapshot() as db:
            row = db.execute(
                "SELECT population, fitness FROM checkpoints WHERE generation = ?", (generation,)
            ).fetchone()
        if row is None:
            raise InputError(f"no checkpoint for generation {generation}")
        fitness = None if row[1] is None else np.frombuffer(row[1], dtype="<f8")
        return unpack_population(row[0]), fitness

    def scored_checkpoints(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Every scored generation's population and fitness, from generation 0 on: what a
        search replays to stand where a run stopped."""
        with self.snapshot() as db:
            rows = db.execute(
                "SELECT generation, population, fitness FROM checkpoints"
                " WHERE fitness IS NOT NULL ORDER BY generation"
            ).fetchall()
        for expected, (generation, _, _) in enumerate(rows):
            if generation != expected:
                raise InputError(f"the store has no scored checkpoint for generation {expected}")
        return [(unpack_population(p), np.frombuffer(f, dtype="<f8")) for _, p, f in rows]

    def generations(self) -> list[GenerationStats]:
        with self.snapshot() as db:
            rows = db.execute(
                f"SELECT {_GENERATION_COLUMNS} FROM generations ORDER BY generation"
            ).fetchall()
        return [GenerationStats(*row) for row in rows]

    # --- evaluations (and the cache) ---------------------------------------------

    def cached(self, keys: Iterable[EvalKey]) -> dict[EvalKey, Episode]:
        keys = list(keys)
        out = {}
        with self.snapshot() as db:
            for k in keys:
                row = db.execute(
                    "SELECT episode FROM evaluations"
                    " WHERE motion_hash=? AND engine=? AND settings_id=? AND scenario_id=?",
                    (k.motion_hash, k.engine, k.settings_id, k.scenario_id),
                ).fetchone()
                if row is not None:
                    out[k] = Episode.from_dict(json.loads(row[0]))
        return out

    def put_evaluations(self, rows: Iterable[tuple[EvalKey, str | None, Episode, str]]) -> int:
        """Store (key, genome hex, episode, worker) rows; an existing key is kept as it is
        (evaluations are deterministic, so a repeat is the same episode). Returns rows added."""
        added = 0
        with self.transaction() as db:
            for key, genome_hex, episode, worker in rows:
                cur = db.execute(
                    "INSERT OR IGNORE INTO evaluations VALUES (?,?,?,?,?,?,?,?)",
                    (
                        key.motion_hash,
                        key.engine,
                        key.settings_id,
                        key.scenario_id,
                        genome_hex,
                        json.dumps(episode.to_dict()),
                        worker,
                        time.time(),
                    ),
                )
                added += cur.rowcount
        return added

    def episodes_of(self, engine: str, settings_id: str) -> list[tuple[str, str, Episode]]:
        """Every stored play of one engine under one settings id that names its genome:
        (genome hex, scenario id, episode), in the order they were stored."""
        with self.snapshot() as db:
            rows = db.execute(
                "SELECT genome, scenario_id, episode FROM evaluations"
                " WHERE engine=? AND settings_id=? AND genome IS NOT NULL ORDER BY created, rowid",
                (engine, settings_id),
            ).fetchall()
        return [(g, sid, Episode.from_dict(json.loads(e))) for g, sid, e in rows]

    def count_evaluations(self) -> int:
        with self.snapshot() as db:
            return db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]

    def worker_busy(self) -> dict[str, float]:
        """Each worker's share of the run's evaluating time it spent simulating: the wall
        time of its episodes over the span from the first episode's start to the last
        one's storing (how well the pool kept it fed)."""
        with self.snapshot() as db:
            rows = db.execute(
                "SELECT worker, json_extract(episode, '$.wall_s'), created FROM evaluations"
            ).fetchall()
        if not rows:
            return {}
        span = max(c for _, _, c in rows) - min(c - w for _, w, c in rows)
        busy: dict[str, float] = {}
        for worker, wall, _ in rows:
            busy[worker] = busy.get(worker, 0.0) + wall
        return {w: b / span for w, b in sorted(busy.items())}

    def audit(self, actor: str, event: str, detail: dict[str, Any]) -> None:
        with self.transaction() as db:
            _audit(db, actor, event, detail)

    def audit_log(self) -> list[dict[str, Any]]:
        with self.snapshot() as db:
            rows = db.execute("SELECT time, actor, event, detail FROM audit ORDER BY id").fetchall()
        return [{"time": t, "actor": a, "event": e, "detail": json.loads(d)} for t, a, e, d in rows]


def _put_checkpoint(
    db: sqlite3.Connection, generation: int, population: np.ndarray, rng_state: Mapping[str, Any]
) -> None:
    db.execute(
        "INSERT OR REPLACE INTO checkpoints VALUES (?, ?, NULL, ?, ?)",
        (generation, pack_population(population), json.dumps(rng_state), time.time()),
    )


def _audit(db: sqlite3.Connection, actor: str, event: str, detail: dict[str, Any]) -> None:
    db.execute(
        "INSERT INTO audit (time, actor, event, detail) VALUES (?,?,?,?)",
        (time.time(), actor, event, json.dumps(detail)),
    )
