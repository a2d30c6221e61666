"""The gate's tables in the run store: candidates, their verdicts per speed and trials,
every transition, the tickets issued, the executions reported (read and written by
:mod:`evolver.gate.execution_table`), and the reality study's episodes. Stores written
before validation per speed are migrated on opening: their trials were played at speed 1
and their study episodes are repeat 0 at speed 1; their tickets, which named no robot, are
taken back."""

from __future__ import annotations

import json
import re
import sqlite3
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evolver.gate.execution_table import ExecutionTable
from evolver.store import RunStore
from models.errors import InputError
from models.gate.lifecycle import GateError, check
from models.gate.speeds import SpeedVerdict
from models.gate.tickets import Ticket
from models.motion import genome
from models.motion.keyframes import Motion
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.vocab import CandidateState, Engine, Verdict
from models.wire.candidate_records import Transition, Trial

SCHEMA = """
CREATE TABLE IF NOT EXISTS candidates (
    id TEXT PRIMARY KEY, genome TEXT NOT NULL UNIQUE, motion_hash TEXT NOT NULL,
    generation INTEGER NOT NULL, fitness REAL NOT NULL, state TEXT NOT NULL, verdict TEXT,
    reason TEXT, created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    candidate TEXT NOT NULL, stage INTEGER NOT NULL, speed REAL NOT NULL, trial INTEGER NOT NULL,
    engine TEXT NOT NULL, scenario TEXT NOT NULL, episode TEXT NOT NULL,
    PRIMARY KEY (candidate, stage, speed, trial));
CREATE TABLE IF NOT EXISTS speed_verdicts (
    candidate TEXT NOT NULL, speed REAL NOT NULL, verdict TEXT, reason TEXT NOT NULL,
    reference_fitness REAL NOT NULL, predicted_ball_dx REAL NOT NULL,
    PRIMARY KEY (candidate, speed));
CREATE TABLE IF NOT EXISTS transitions (
    id INTEGER PRIMARY KEY AUTOINCREMENT, candidate TEXT NOT NULL, time REAL NOT NULL,
    from_state TEXT NOT NULL, to_state TEXT NOT NULL, cause TEXT NOT NULL, actor TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS tickets (
    nonce TEXT PRIMARY KEY, candidate TEXT NOT NULL, target TEXT NOT NULL, robot TEXT NOT NULL,
    speed REAL NOT NULL, expires REAL NOT NULL, issued REAL NOT NULL, operator TEXT NOT NULL,
    revoked TEXT);
CREATE TABLE IF NOT EXISTS executions (
    id TEXT PRIMARY KEY, candidate TEXT NOT NULL, robot TEXT NOT NULL, target TEXT NOT NULL,
    speed REAL NOT NULL, state TEXT NOT NULL, summary TEXT NOT NULL, started REAL NOT NULL,
    updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS studies (
    candidate TEXT NOT NULL, reality TEXT NOT NULL, speed REAL NOT NULL, repeat INTEGER NOT NULL,
    episode TEXT NOT NULL, created REAL NOT NULL, PRIMARY KEY (candidate, reality, speed, repeat));
"""
#: Tables whose older form lacks a column: (table, column, how old rows fill the new form).
MIGRATIONS = (
    ("trials", "speed", "candidate, stage, 1.0, trial, engine, scenario, episode"),
    ("studies", "speed", "candidate, reality, 1.0, 0, episode, created"),
    (
        "tickets",
        "revoked",
        "nonce, candidate, target, '', speed, expires, issued, operator,"
        " 'issued before tickets named their robot'",
    ),
)


def _current(db: sqlite3.Connection) -> bool:
    """Whether the store has every gate table, each with its latest columns."""
    tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if not set(re.findall(r"CREATE TABLE IF NOT EXISTS (\w+)", SCHEMA)) <= tables:
        return False
    return all(
        column in [r[1] for r in db.execute(f"PRAGMA table_info({table})")]
        for table, column, _ in MIGRATIONS
    )


@dataclass(frozen=True)
class Candidate:
    id: str
    genome: str
    motion_hash: str
    generation: int
    fitness: float
    state: str
    verdict: str | None
    reason: str | None


def stored_motion(db: Path, candidate: str) -> Motion:
    """A candidate's motion from a run store, decoded with the run file's own genome
    coding (validated as ``dualsim-evolver`` validates it): what the tools read."""
    if not db.exists():
        raise InputError(f"{db}: no such file")
    with RunStore(db) as store:
        record = store.run()
        c = GateStore(store).get(candidate)
        if record is None or c is None:
            raise InputError(f"{db} holds no candidate {candidate!r} (see dualsim-gate list)")
        coding = RunConfig.from_dict(record.config).genome
    return genome.decode(genome.from_hex(c.genome), coding)


@dataclass(frozen=True)
class IssuedTicket:
    """A ticket as the gate issued it, and why it was taken back (None: it was not)."""

    nonce: str
    candidate: str
    target: str
    robot: str
    speed: float
    expires: float
    revoked: str | None


@dataclass(frozen=True)
class StudyRow:
    candidate: str
    reality: str
    speed: float
    repeat: int
    episode: Episode


class GateStore(ExecutionTable):
    def __init__(self, store: RunStore) -> None:
        """The gate's tables, made or migrated if they are not as this dualsim writes
        them; a store already so is only read (a reader must not write a store an
        evolver holds)."""
        self.store = store
        with store.snapshot() as db:
            if _current(db):
                return
        with store.transaction() as db:
            for table, column, _ in MIGRATIONS:
                columns = [r[1] for r in db.execute(f"PRAGMA table_info({table})")]
                if columns and column not in columns:
                    db.execute(f"ALTER TABLE {table} RENAME TO {table}_old")
            for statement in SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)
            for table, _, old_rows in MIGRATIONS:
                if db.execute(
                    "SELECT 1 FROM sqlite_master WHERE name = ?", (f"{table}_old",)
                ).fetchone():
                    db.execute(f"INSERT INTO {table} SELECT {old_rows} FROM {table}_old")
                    db.execute(f"DROP TABLE {table}_old")

    def add(
        self,
        cid: str,
        genome: str,
        motion_hash: str,
        generation: int,
        fitness: float,
        cause: str = "",
    ) -> bool:
        """A new candidate in state ``evolved`` (``cause``: why it is one, by default the
        best of its generation); False if this genome already is one."""
        now = time.time()
        with self.store.transaction() as db:
            cur = db.execute(
                "INSERT OR IGNORE INTO candidates VALUES (?,?,?,?,?,?,NULL,NULL,?,?)",
                (cid, genome, motion_hash, generation, fitness, CandidateState.EVOLVED, now, now),
            )
            if cur.rowcount:
                db.execute(
                    "INSERT INTO transitions (candidate, time, from_state, to_state, cause, actor)"
                    " VALUES (?,?,?,?,?,?)",
                    (
                        cid,
                        now,
                        "",
                        CandidateState.EVOLVED,
                        cause or f"best of generation {generation}",
                        "evolver",
                    ),
                )
            return bool(cur.rowcount)

    def get(self, cid: str) -> Candidate | None:
        with self.store.snapshot() as db:
            row = db.execute(
                "SELECT id, genome, motion_hash, generation, fitness, state, verdict,"
                " reason FROM candidates WHERE id = ?",
                (cid,),
            ).fetchone()
        return None if row is None else Candidate(*row)

    def all(self) -> list[Candidate]:
        with self.store.snapshot() as db:
            rows = db.execute(
                "SELECT id, genome, motion_hash, generation, fitness, state, verdict,"
                " reason FROM candidates ORDER BY generation, id"
            ).fetchall()
        return [Candidate(*r) for r in rows]

    def transition(
        self,
        cid: str,
        to: str,
        cause: str,
        actor: str,
        verdict: str | None = None,
        clear_verdict: bool = False,
    ) -> Candidate:
        """Move a candidate, checked against the state machine, recorded with time, cause
        and actor, in one transaction (a refused transition changes nothing)."""
        now = time.time()
        with self.store.transaction() as db:
            row = db.execute(
                "SELECT state, verdict FROM candidates WHERE id = ?", (cid,)
            ).fetchone()
            if row is None:
                raise GateError(f"no candidate {cid!r}")
            state, old_verdict = row
            check(state, to, old_verdict)
            new_verdict = None if clear_verdict else (verdict or old_verdict)
            reason = cause if verdict or clear_verdict else None
            db.execute(
                "UPDATE candidates SET state = ?, verdict = ?, reason = COALESCE(?, reason),"
                " updated = ? WHERE id = ?",
                (to, new_verdict, reason, now, cid),
            )
            db.execute(
                "INSERT INTO transitions (candidate, time, from_state, to_state, cause, actor)"
                " VALUES (?,?,?,?,?,?)",
                (cid, now, state, to, cause, actor),
            )
        updated = self.get(cid)
        if updated is None:  # it was there a moment ago
            raise GateError(f"no candidate {cid!r}")
        return updated

    def put_trials(
        self,
        cid: str,
        stage: int,
        speed: float,
        engine: str,
        trials: list[tuple[dict[str, Any], Episode]],
    ) -> None:
        with self.store.transaction() as db:
            db.execute(
                "DELETE FROM trials WHERE candidate = ? AND stage = ? AND speed = ?",
                (cid, stage, speed),
            )
            db.executemany(
                "INSERT INTO trials VALUES (?,?,?,?,?,?,?)",
                [
                    (cid, stage, speed, k, engine, json.dumps(sc), json.dumps(ep.to_dict()))
                    for k, (sc, ep) in enumerate(trials)
                ],
            )

    def clear_trials(self, cid: str) -> None:
        """Forget a candidate's trials and verdicts per speed (before validating again)."""
        with self.store.transaction() as db:
            db.execute("DELETE FROM trials WHERE candidate = ?", (cid,))
            db.execute("DELETE FROM speed_verdicts WHERE candidate = ?", (cid,))

    def trials(self, cid: str) -> tuple[Trial, ...]:
        with self.store.snapshot() as db:
            rows = db.execute(
                "SELECT stage, trial, engine, scenario, episode, speed FROM trials"
                " WHERE candidate = ? ORDER BY stage, speed, trial",
                (cid,),
            ).fetchall()
        return tuple(
            Trial(
                st,
                t,
                Engine(e),
                Scenario.from_dict(json.loads(sc)),
                Episode.from_dict(json.loads(ep)),
                sp,
            )
            for st, t, e, sc, ep, sp in rows
        )

    def put_speed(self, cid: str, v: SpeedVerdict) -> None:
        with self.store.transaction() as db:
            db.execute(
                "INSERT OR REPLACE INTO speed_verdicts VALUES (?,?,?,?,?,?)",
                (cid, v.speed, v.verdict, v.reason, v.reference_fitness, v.predicted_ball_dx),
            )

    def speeds(self, cid: str) -> tuple[SpeedVerdict, ...]:
        with self.store.snapshot() as db:
            rows = db.execute(
                "SELECT speed, verdict, reason, reference_fitness, predicted_ball_dx"
                " FROM speed_verdicts WHERE candidate = ? ORDER BY speed",
                (cid,),
            ).fetchall()
        return tuple(SpeedVerdict(s, Verdict(v), r, f, b) for s, v, r, f, b in rows)

    def history(self, cid: str) -> tuple[Transition, ...]:
        with self.store.snapshot() as db:
            rows = db.execute(
                "SELECT time, from_state, to_state, cause, actor FROM transitions"
                " WHERE candidate = ? ORDER BY id",
                (cid,),
            ).fetchall()
        return tuple(Transition(t, f, CandidateState(to), c, a) for t, f, to, c, a in rows)

    def put_ticket(self, ticket: Ticket, operator: str) -> None:
        with self.store.transaction() as db:
            db.execute(
                "INSERT INTO tickets VALUES (?,?,?,?,?,?,?,?,NULL)",
                (
                    ticket.nonce,
                    ticket.candidate,
                    ticket.target,
                    ticket.robot,
                    ticket.speed,
                    ticket.expires,
                    time.time(),
                    operator,
                ),
            )

    def revoke_tickets(self, cid: str, why: str) -> int:
        """Take back every ticket of ``cid`` still outstanding; returns how many."""
        with self.store.transaction() as db:
            return db.execute(
                "UPDATE tickets SET revoked = ? WHERE candidate = ? AND revoked IS NULL"
                " AND expires > ?",
                (why, cid, time.time()),
            ).rowcount

    def ticket(self, nonce: str) -> IssuedTicket | None:
        with self.store.snapshot() as db:
            row = db.execute(
                "SELECT nonce, candidate, target, robot, speed, expires, revoked FROM tickets"
                " WHERE nonce = ?",
                (nonce,),
            ).fetchone()
        return None if row is None else IssuedTicket(*row)

    def put_study(self, rows: list[StudyRow]) -> None:
        """Store a study's plays; they replace every earlier play of the same candidate on
        the same reality at the same speed (a study run again with fewer repeats leaves
        none of the old ones behind)."""
        with self.store.transaction() as db:
            db.executemany(
                "DELETE FROM studies WHERE candidate = ? AND reality = ? AND speed = ?",
                sorted({(r.candidate, r.reality, r.speed) for r in rows}),
            )
            db.executemany(
                "INSERT OR REPLACE INTO studies VALUES (?,?,?,?,?,?)",
                [
                    (
                        r.candidate,
                        r.reality,
                        r.speed,
                        r.repeat,
                        json.dumps(r.episode.to_dict()),
                        time.time(),
                    )
                    for r in rows
                ],
            )

    def clear_studies(self) -> int:
        """Forget every study play (they were played under another gate's settle);
        returns how many there were."""
        with self.store.transaction() as db:
            return db.execute("DELETE FROM studies").rowcount

    def studies(self, reality: str | None = None) -> list[StudyRow]:
        """Every study play, or only those on ``reality``."""
        where, args = ("WHERE reality = ?", (reality,)) if reality is not None else ("", ())
        with self.store.snapshot() as db:
            rows = db.execute(
                f"SELECT candidate, reality, speed, repeat, episode FROM studies {where}"
                " ORDER BY reality, speed, candidate, repeat",
                args,
            ).fetchall()
        return [StudyRow(c, r, s, k, Episode.from_dict(json.loads(e))) for c, r, s, k, e in rows]
