"""The gate end to end: a real evolution, real validation workers, Zenoh verbs, the CLI."""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from models.gate.tickets import Ticket, load_key, verify
from models.motion.keyframes import Motion
from models.wire.candidates import CandidateView, GateReply, GateRequest
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_CANDIDATE, RUN_GATE

BIN = Path(sys.executable).parent
RUN = """
[run]
population = 10
generations = 4
engine = "mujoco"
seed = 4
[sim]
episode_s = 2.5
[gate]
threshold = 50.0
trials = 3
validator_workers = 0
max_speed = 0.5
"""


def ask(session: zenoh.Session, verb: str, **fields) -> tuple[bool, object]:
    payload = GateRequest(verb, **fields).encode() if fields else None
    replies = list(session.get(RUN_GATE.build(run="grun", verb=verb), payload=payload, timeout=30))
    assert len(replies) == 1
    r = replies[0]
    if r.ok is not None:
        return True, GateReply.decode(r.ok.payload.to_bytes()).to_dict()
    return False, decode_error(r.err.payload.to_bytes())


@pytest.fixture
def served_run(tmp_path, endpoint, endpoint2, zsession):
    """A finished short run whose evolver keeps serving the gate; candidate updates
    collected from Zenoh."""
    updates: list[dict] = []
    judged = threading.Condition()

    def on_candidate(sample: zenoh.Sample) -> None:
        with judged:
            updates.append(CandidateView.decode(sample.payload.to_bytes()).to_dict())
            judged.notify_all()

    sub = zsession.declare_subscriber(RUN_CANDIDATE.wildcard(run="grun"), on_candidate)
    config = tmp_path / "run.toml"
    config.write_text(RUN)
    db = tmp_path / "gate.db"
    proc = subprocess.Popen(
        [
            str(BIN / "dualsim-evolver"),
            "run",
            "--db",
            str(db),
            "--config",
            str(config),
            "--local-workers",
            "2",
            "--run-id",
            "grun",
            "--serve",
            "-e",
            endpoint,
            "-l",
            endpoint2,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with judged:
            ok = judged.wait_for(
                lambda: (
                    len({u["id"] for u in updates}) >= 2
                    and all(u["verdict"] for u in _latest(updates).values())
                ),
                timeout=180,
            )
        assert ok, "no judged candidates in time"
        yield db, zsession, updates
    finally:
        sub.undeclare()
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)


def _latest(updates: list[dict]) -> dict[str, dict]:
    return {u["id"]: u for u in updates}


def test_candidates_get_verdicts_in_the_store_and_on_zenoh(served_run):
    db, session, updates = served_run
    ok, body = ask(session, "list")
    assert ok
    listed = {c["id"]: c for c in body["candidates"]}
    assert set(listed) == set(_latest(updates))
    for c in listed.values():
        assert c["verdict"] in ("validated", "marginal", "unstable")
        assert c["state"] == c["verdict"]
        assert len(c["trials"]) == 3 and {t["engine"] for t in c["trials"]} == {"mujoco"}
    with sqlite3.connect(db) as con:
        stored = dict(con.execute("SELECT id, verdict FROM candidates").fetchall())
        steps = con.execute(
            "SELECT candidate, from_state, to_state, actor FROM transitions ORDER BY id"
        ).fetchall()
    assert stored == {k: v["verdict"] for k, v in listed.items()}
    for cid in stored:
        path = [(f, t) for c, f, t, _ in steps if c == cid]
        assert path[:2] == [("", "evolved"), ("evolved", "validating")]
        assert path[2][0] == "validating"


def test_approve_reject_revalidate_over_zenoh(served_run):
    db, session, updates = served_run
    views = _latest(updates)
    cid = next((c for c, v in views.items() if v["verdict"] == "validated"), None)
    if cid is None:
        pytest.skip("this seed produced no validated candidate")
    ok, body = ask(session, "approve", candidate=cid, target="mock", speed=0.25)
    assert ok, body
    ticket = Ticket.from_dict(body["ticket"])
    motion = Motion.from_dict(body["motion"])
    verify(
        load_key(db.with_name(db.name + ".ticket-key")), ticket, motion.content_hash(), "mock", 0.25
    )
    assert body["candidate"]["state"] == "approved"

    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=0.9)
    assert not ok and "above the gate's maximum 0.5" in why
    ok, why = ask(session, "approve", candidate="nobody", target="mock", speed=0.25)
    assert not ok and "no candidate 'nobody'" in why

    ok, body = ask(session, "reject", candidate=cid, reason="looks risky")
    assert ok and body["candidate"]["state"] == "rejected"
    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=0.25)
    assert not ok and "cannot become 'approved'" in why

    ok, body = ask(session, "revalidate", candidate=cid)
    assert (
        ok and body["candidate"]["state"] == "validating" and body["candidate"]["verdict"] is None
    )
    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=0.25)
    assert not ok  # not validated again yet


def test_garbage_to_a_gate_verb_is_refused_and_the_gate_keeps_serving(served_run):
    _, session, _ = served_run
    key = RUN_GATE.build(run="grun", verb="approve")
    (reply,) = list(session.get(key, payload=b"\x00\x01garbage", timeout=30))
    assert reply.err is not None and "not MessagePack" in decode_error(reply.err.payload.to_bytes())
    assert ask(session, "list")[0]


def test_gate_cli_offline_and_the_study(tmp_path, served_run):
    db, _session, _ = served_run
    listed = subprocess.run(
        [str(BIN / "dualsim-gate"), "list", "--db", str(db), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert listed.returncode == 0, listed.stderr
    candidates = json.loads(listed.stdout)
    assert candidates and all("trials" in c and "verdict" in c for c in candidates)
    study = subprocess.run(
        [
            str(BIN / "dualsim-gate"),
            "study",
            "--db",
            str(db),
            "--json",
            "-l",
            "tcp/127.0.0.1:17765",
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert study.returncode == 0, study.stderr
    result = json.loads(study.stdout)
    assert set(result) == {"reality-mujoco", "reality-bullet"}
    # The run goes on meanwhile: the study sees what was there between the two lists.
    after = json.loads(
        subprocess.run(
            [str(BIN / "dualsim-gate"), "list", "--db", str(db), "--json"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    judged = [sum(1 for c in cs if c["verdict"]) for cs in (candidates, after)]
    for r in result.values():
        counted = sum(sum(row.values()) for row in r["table"].values())
        assert len(candidates) <= counted + r["not_yet_judged"] <= len(after)
        assert judged[0] <= counted <= judged[1]


def test_outcomes_from_a_bridge_are_stored_with_the_candidate(served_run):
    from models.wire.keys import ROBOT_OUTCOME
    from models.wire.robot_protocol import Outcome, Summary

    db, session, updates = served_run
    cid = next((c for c, v in _latest(updates).items() if v["verdict"] == "validated"), None)
    if cid is None:
        pytest.skip("this seed produced no validated candidate")
    ok, body = ask(session, "approve", candidate=cid, target="mock", speed=0.25)
    assert ok, body
    arrived = threading.Event()
    sub = session.declare_subscriber(
        RUN_CANDIDATE.build(run="grun", candidate=cid),
        lambda s: (
            CandidateView.decode(s.payload.to_bytes()).to_dict()["state"] == "fell"
            and arrived.set()
        ),
    )
    key = ROBOT_OUTCOME.build(robot="mocky", execution="x1")
    motion_hash = body["ticket"]["motion_hash"]
    for state, progress in (("running", 0.3), ("running", 0.6), ("fell", 0.7)):
        out = Outcome(
            "x1",
            "mocky",
            cid,
            motion_hash,
            "mock",
            0.25,
            state,
            progress,
            "torso past 45 deg" if state == "fell" else "",
            1.0,
            Summary(duration_s=2.0),
        )
        session.put(key, out.encode())
    session.put(key, b"garbage is logged, not fatal")
    try:
        assert arrived.wait(30), "the fall never reached the candidate"
    finally:
        sub.undeclare()
    ok, body = ask(session, "list", candidate=cid)
    (view,) = body["candidates"]
    assert view["state"] == "fell"
    (execution,) = view["executions"]
    assert execution["id"] == "x1" and execution["state"] == "fell"
    assert execution["summary"]["reason"] == "torso past 45 deg"
    with sqlite3.connect(db) as con:
        path = [
            r[0]
            for r in con.execute(
                "SELECT to_state FROM transitions WHERE candidate = ? ORDER BY id", (cid,)
            )
        ]
    assert path[-3:] == ["approved", "executing", "fell"]


def test_outcomes_kept_by_a_bridge_reach_the_store_when_it_comes_up(served_run):
    """The evolver asks every bridge that appears for the outcomes it kept: an
    execution that ended while the evolver was away is stored all the same."""
    from models.wire.keys import ROBOT_OUTCOME, ROBOT_TOKEN
    from models.wire.robot_protocol import Outcome, Summary

    db, session, updates = served_run
    cid = next(iter(_latest(updates)))
    kept = Outcome(
        "late1", "away", cid, "0" * 64, "mock", 0.25, "aborted", 0.4, "e-stop: test", 1.0, Summary()
    )

    def answer(query: zenoh.Query) -> None:
        query.reply(ROBOT_OUTCOME.build(robot="away", execution="late1"), kept.encode())

    queryable = session.declare_queryable(ROBOT_OUTCOME.wildcard(robot="away"), answer)
    token = session.liveliness().declare_token(ROBOT_TOKEN.build(robot="away"))
    try:
        deadline = time.monotonic() + 30
        while True:
            with sqlite3.connect(db) as con:
                row = con.execute(
                    "SELECT candidate, state FROM executions WHERE id = 'late1'"
                ).fetchone()
            if row is not None:
                break
            assert time.monotonic() < deadline, "the kept outcome never reached the store"
            time.sleep(0.1)
    finally:
        token.undeclare()
        queryable.undeclare()
    assert row == (cid, "aborted")
