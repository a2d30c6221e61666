"""The gate's tables in the run store: candidates, their trials, every transition, the
tickets issued, the executions reported, and the reality study's episodes."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evolver.store import RunStore
from models.errors import InputError
from models.gate.lifecycle import GateError, check
from models.motion import genome
from models.motion.keyframes import Motion
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.vocab import CandidateState, Engine, ExecutionState, Target
from models.wire.candidates import ExecutionRecord, Transition, Trial
from models.wire.codec import Fields
from models.wire.robot_protocol import Summary

SCHEMA = """
CREATE TABLE IF NOT EXISTS candidates (
    id TEXT PRIMARY KEY, genome TEXT NOT NULL UNIQUE, motion_hash TEXT NOT NULL,
    generation INTEGER NOT NULL, fitness REAL NOT NULL, state TEXT NOT NULL, verdict TEXT,
    reason TEXT, created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS trials (
    candidate TEXT NOT NULL, stage INTEGER NOT NULL, trial INTEGER NOT NULL, engine TEXT NOT NULL,
    scenario TEXT NOT NULL, episode TEXT NOT NULL, PRIMARY KEY (candidate, stage, trial));
CREATE TABLE IF NOT EXISTS transitions (
    id INTEGER PRIMARY KEY AUTOINCREMENT, candidate TEXT NOT NULL, time REAL NOT NULL,
    from_state TEXT NOT NULL, to_state TEXT NOT NULL, cause TEXT NOT NULL, actor TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS tickets (
    nonce TEXT PRIMARY KEY, candidate TEXT NOT NULL, target TEXT NOT NULL, speed REAL NOT NULL,
    expires REAL NOT NULL, issued REAL NOT NULL, operator TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS executions (
    id TEXT PRIMARY KEY, candidate TEXT NOT NULL, robot TEXT NOT NULL, target TEXT NOT NULL,
    speed REAL NOT NULL, state TEXT NOT NULL, summary TEXT NOT NULL, started REAL NOT NULL,
    updated REAL NOT NULL);
CREATE TABLE IF NOT EXISTS studies (
    candidate TEXT NOT NULL, reality TEXT NOT NULL, episode TEXT NOT NULL, created REAL NOT NULL,
    PRIMARY KEY (candidate, reality));
"""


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


class GateStore:
    def __init__(self, store: RunStore) -> None:
        self.store = store
        with store._tx() as db:
            for statement in SCHEMA.split(";"):
                if statement.strip():
                    db.execute(statement)

    def add(self, cid: str, genome: str, motion_hash: str, generation: int, fitness: float) -> bool:
        """A new candidate in state ``evolved``; False if this genome already is one."""
        now = time.time()
        with self.store._tx() as db:
            cur = db.execute(
                "INSERT OR IGNORE INTO candidates VALUES (?,?,?,?,?,'evolved',NULL,NULL,?,?)",
                (cid, genome, motion_hash, generation, fitness, now, now),
            )
            if cur.rowcount:
                db.execute(
                    "INSERT INTO transitions (candidate, time, from_state, to_state, cause, actor)"
                    " VALUES (?,?,?,?,?,?)",
                    (cid, now, "", "evolved", f"best of generation {generation}", "evolver"),
                )
            return bool(cur.rowcount)

    def get(self, cid: str) -> Candidate | None:
        with self.store._tx() as db:
            row = db.execute(
                "SELECT id, genome, motion_hash, generation, fitness, state, verdict,"
                " reason FROM candidates WHERE id = ?",
                (cid,),
            ).fetchone()
        return None if row is None else Candidate(*row)

    def all(self) -> list[Candidate]:
        with self.store._tx() as db:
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
        with self.store._tx() as db:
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
        return self.get(cid)  # type: ignore[return-value]  (it exists: we just updated it)

    def put_trials(
        self, cid: str, stage: int, engine: str, trials: list[tuple[dict[str, Any], Episode]]
    ) -> None:
        with self.store._tx() as db:
            db.execute("DELETE FROM trials WHERE candidate = ? AND stage = ?", (cid, stage))
            db.executemany(
                "INSERT INTO trials VALUES (?,?,?,?,?,?)",
                [
                    (cid, stage, k, engine, json.dumps(sc), json.dumps(ep.to_dict()))
                    for k, (sc, ep) in enumerate(trials)
                ],
            )

    def clear_trials(self, cid: str) -> None:
        with self.store._tx() as db:
            db.execute("DELETE FROM trials WHERE candidate = ?", (cid,))

    def trials(self, cid: str) -> tuple[Trial, ...]:
        with self.store._tx() as db:
            rows = db.execute(
                "SELECT stage, trial, engine, scenario, episode FROM trials"
                " WHERE candidate = ? ORDER BY stage, trial",
                (cid,),
            ).fetchall()
        return tuple(
            Trial(
                s,
                t,
                Engine(e),
                Scenario.from_dict(json.loads(sc)),
                Episode.from_dict(json.loads(ep)),
            )
            for s, t, e, sc, ep in rows
        )

    def history(self, cid: str) -> tuple[Transition, ...]:
        with self.store._tx() as db:
            rows = db.execute(
                "SELECT time, from_state, to_state, cause, actor FROM transitions"
                " WHERE candidate = ? ORDER BY id",
                (cid,),
            ).fetchall()
        return tuple(Transition(t, f, CandidateState(to), c, a) for t, f, to, c, a in rows)

    def put_ticket(
        self, cid: str, nonce: str, target: str, speed: float, expires: float, operator: str
    ) -> None:
        with self.store._tx() as db:
            db.execute(
                "INSERT INTO tickets VALUES (?,?,?,?,?,?,?)",
                (nonce, cid, target, speed, expires, time.time(), operator),
            )

    def ticket(self, nonce: str) -> dict[str, Any] | None:
        with self.store._tx() as db:
            row = db.execute(
                "SELECT candidate, target, speed, expires FROM tickets WHERE nonce = ?", (nonce,)
            ).fetchone()
        return (
            None
            if row is None
            else dict(zip(("candidate", "target", "speed", "expires"), row, strict=True))
        )

    def put_execution(
        self,
        eid: str,
        cid: str,
        robot: str,
        target: str,
        speed: float,
        state: str,
        summary: dict[str, Any],
    ) -> bool:
        """Insert or update an execution; False if it was already in this state."""
        now = time.time()
        with self.store._tx() as db:
            row = db.execute("SELECT state FROM executions WHERE id = ?", (eid,)).fetchone()
            if row is not None and row[0] == state:
                return False
            if row is None:
                db.execute(
                    "INSERT INTO executions VALUES (?,?,?,?,?,?,?,?,?)",
                    (eid, cid, robot, target, speed, state, json.dumps(summary), now, now),
                )
            else:
                db.execute(
                    "UPDATE executions SET state = ?, summary = ?, updated = ? WHERE id = ?",
                    (state, json.dumps(summary), now, eid),
                )
            return True

    def executions(self, cid: str) -> tuple[ExecutionRecord, ...]:
        with self.store._tx() as db:
            rows = db.execute(
                "SELECT id, robot, target, speed, state, summary, started FROM executions"
                " WHERE candidate = ? ORDER BY started",
                (cid,),
            ).fetchall()
        out = []
        for i, r, t, s, st, su, sa in rows:
            # Older or partial records lack some figures: they read as the defaults.
            summary = Fields(Summary().to_dict() | json.loads(su), f"execution {i} summary")
            reason = summary.data.get("reason", "")
            progress = summary.data.get("progress", 0.0)
            out.append(
                ExecutionRecord(
                    i,
                    r,
                    Target(t),
                    s,
                    ExecutionState(st),
                    sa,
                    reason,
                    progress,
                    Summary.from_fields(summary),
                )
            )
        return tuple(out)

    def put_study(self, cid: str, reality: str, episode: Episode) -> None:
        with self.store._tx() as db:
            db.execute(
                "INSERT OR REPLACE INTO studies VALUES (?,?,?,?)",
                (cid, reality, json.dumps(episode.to_dict()), time.time()),
            )

    def studies(self) -> list[tuple[str, str, Episode]]:
        with self.store._tx() as db:
            rows = db.execute("SELECT candidate, reality, episode FROM studies").fetchall()
        return [(c, r, Episode.from_dict(json.loads(e))) for c, r, e in rows]
