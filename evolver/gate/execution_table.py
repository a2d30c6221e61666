"""The executions the bridges reported, in the run store's ``executions`` table: one
reader turns a row into a record, for a candidate's view and for a robot's ledger."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

from evolver.store import RunStore
from models.errors import InputError
from models.vocab import FINAL_EXECUTION_STATES, ExecutionState, Target
from models.wire.candidate_records import ExecutionRecord, summary_parts
from models.wire.codec import Fields, MessageError
from models.wire.tracking import Summary

COLUMNS = "id, candidate, robot, target, speed, state, summary, started"


@dataclass(frozen=True)
class RobotExecution:
    """One execution as a robot's ledger lists it: whose candidate, what happened, and
    the operator whose ticket it ran on ("" for a ticket this store did not issue)."""

    candidate: str
    record: ExecutionRecord
    operator: str


def _stored(eid: str, text: str) -> tuple[dict[str, Any], str]:
    """The record's reason, progress and summary from a row's summary column, and the
    ticket nonce; or the defaults with the reason it could not be read: a row damaged
    outside this program then hides neither its own state nor a robot's other history."""
    where = f"execution {eid} summary"
    try:
        data = json.loads(text)
        if not isinstance(data, dict):
            raise MessageError(f"{where}: not a JSON object")
        # Older or partial records lack some figures: they read as the defaults.
        f = Fields(Summary().to_dict() | data, where)
        return summary_parts(f), f.str("ticket") if f.optional("ticket") else ""
    except ValueError as err:  # a JSONDecodeError or a MessageError
        return {"reason": f"stored summary unreadable: {err}"}, ""


def _read(row: tuple[Any, ...]) -> tuple[str, str, ExecutionRecord]:
    """(candidate, ticket nonce, record) of one row."""
    eid, cid, robot, target, speed, state, summary_json, started = row
    parts, ticket = _stored(eid, summary_json)
    record = ExecutionRecord(
        eid, robot, Target(target), speed, ExecutionState(state), started, **parts
    )
    return cid, ticket, record


class ExecutionTable:
    """The ``executions`` table of a run store (created with the gate's schema)."""

    store: RunStore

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
        """Insert or update an execution; False if it was already in this state, or in a
        final one: a final state is never overwritten (a late "running" must not reopen a
        ramp step a fall closed)."""
        now = time.time()
        with self.store.transaction() as db:
            row = db.execute("SELECT state FROM executions WHERE id = ?", (eid,)).fetchone()
            if row is not None and (row[0] == state or row[0] in FINAL_EXECUTION_STATES):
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

    def execution_state(self, eid: str) -> str | None:
        """The stored state of execution ``eid`` (None: not stored)."""
        with self.store.snapshot() as db:
            row = db.execute("SELECT state FROM executions WHERE id = ?", (eid,)).fetchone()
        return None if row is None else str(row[0])

    def put_ball(self, eid: str, robot: str, ball_m: float) -> None:
        """Record the ball travel measured by hand in one stored play of ``robot``; an
        InputError says why not (unknown, another robot's, or not a play that stood)."""
        with self.store.transaction() as db:
            row = db.execute(
                "SELECT robot, state, summary FROM executions WHERE id = ?", (eid,)
            ).fetchone()
            if row is None:
                raise InputError(f"no execution {eid!r} is stored")
            if row[0] != robot:
                raise InputError(f"execution {eid} ran on {row[0]!r}, not {robot!r}")
            if row[1] != ExecutionState.TRANSFERRED:
                raise InputError(
                    f"execution {eid} {row[1]}: only a play that stood has a ball travel to "
                    "measure (a fall counts as none)"
                )
            summary = json.loads(row[2]) | {"ball_m": ball_m}
            db.execute(
                "UPDATE executions SET summary = ?, updated = ? WHERE id = ?",
                (json.dumps(summary), time.time(), eid),
            )

    def execution_of_ticket(self, nonce: str) -> str | None:
        """The execution stored as run on ticket ``nonce`` (None: none)."""
        with self.store.snapshot() as db:
            row = db.execute(
                "SELECT id FROM executions WHERE json_extract(summary, '$.ticket') = ?"
                " ORDER BY started LIMIT 1",
                (nonce,),
            ).fetchone()
        return None if row is None else str(row[0])

    def _rows(self, column: str, value: str) -> list[tuple[Any, ...]]:
        """The executions whose ``column`` (candidate or robot) is ``value``, oldest first."""
        with self.store.snapshot() as db:
            return db.execute(
                f"SELECT {COLUMNS} FROM executions WHERE {column} = ? ORDER BY started, id",
                (value,),
            ).fetchall()

    def executions(self, cid: str) -> tuple[ExecutionRecord, ...]:
        """The candidate's executions on every robot, oldest first."""
        return tuple(_read(r)[2] for r in self._rows("candidate", cid))

    def robot_executions(self, robot: str) -> list[RobotExecution]:
        """Every execution on ``robot``, oldest first, with its ticket's operator."""
        rows = self._rows("robot", robot)
        with self.store.snapshot() as db:
            operators = dict(db.execute("SELECT nonce, operator FROM tickets").fetchall())
        out = []
        for row in rows:
            cid, nonce, record = _read(row)
            out.append(RobotExecution(cid, record, operators.get(nonce, "")))
        return out

    def robots(self) -> list[str]:
        """The robots with executions stored."""
        with self.store.snapshot() as db:
            return [r[0] for r in db.execute("SELECT DISTINCT robot FROM executions ORDER BY 1")]
