"""The gate end to end: a real evolution, real validation workers, Zenoh verbs, the CLI."""

from __future__ import annotations

import sqlite3
import threading
import time

import zenoh
from served_run import ask, latest

from models.gate.tickets import Ticket, load_key, verify
from models.motion.keyframes import Motion
from models.task.scenario import Scenario
from models.wire.candidates import CandidateView
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_CANDIDATE, RUN_GATE


def test_candidates_get_verdicts_in_the_store_and_on_zenoh(served_run):
    db, session, updates = served_run
    ok, body = ask(session, "list")
    assert ok
    listed = {c["id"]: c for c in body["candidates"]}
    assert set(listed) == set(latest(updates))
    for c in listed.values():
        assert c["verdict"] in ("validated", "marginal", "unstable")
        assert c["state"] == c["verdict"]
        speeds = {v["speed"]: v["verdict"] for v in c["speeds"]}
        assert sorted(speeds) == [0.25, 0.3, 0.5, 1.0]  # the run's [gate] speeds, each judged
        best = next(v for v in ("validated", "marginal", "unstable") if v in speeds.values())
        assert c["verdict"] == best  # the candidate's verdict is its best speed's
        for speed in speeds:  # one stage: the unperturbed play, then the 3 trials, per speed
            played = [t for t in c["trials"] if t["speed"] == speed]
            assert [t["trial"] for t in played] == [0, 1, 2, 3]
            assert {t["engine"] for t in played} == {"mujoco"}
            assert Scenario.from_dict(played[0]["scenario"]) == Scenario()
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
    views = latest(updates)
    passed = {
        c: [s["speed"] for s in v["speeds"] if s["verdict"] == "validated" and s["speed"] <= 0.5]
        for c, v in views.items()
    }
    cid = next(c for c, speeds in passed.items() if speeds)
    speed = passed[cid][0]
    for other in (0.25, 0.5):  # a speed the gate did not validate gets no ticket
        if other not in passed[cid]:
            ok, why = ask(
                session, "approve", candidate=cid, target="mock", robot="mocky", speed=other
            )
            assert not ok and f"speed {other:g} is " in why and "validated at" in why
    ok, why = ask(session, "approve", candidate=cid, target="mock", robot="mocky", speed=0.4)
    assert not ok and "speed 0.4 was not validated" in why
    ok, body = ask(session, "approve", candidate=cid, target="mock", robot="mocky", speed=speed)
    assert ok, body
    ticket = Ticket.from_dict(body["ticket"])
    motion = Motion.from_dict(body["motion"])
    verify(
        load_key(db.with_name(db.name + ".ticket-key")),
        ticket,
        motion.content_hash(),
        "mock",
        speed,
        "mocky",
    )
    assert body["candidate"]["state"] == "approved"
    assert (ticket.robot, ticket.run, ticket.settle_s) == ("mocky", "grun", 1.0)
    assert ticket.episode_s == 2.5  # the run's T: what the gate validated and a bridge plays
    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=speed)
    assert not ok and "name the robot" in why

    ok, why = ask(session, "approve", candidate=cid, target="mock", robot="mocky", speed=0.9)
    assert not ok and "above the gate's maximum 0.5" in why
    ok, why = ask(session, "approve", candidate="nobody", target="mock", robot="mocky", speed=0.25)
    assert not ok and "no candidate 'nobody'" in why

    ok, body = ask(session, "reject", candidate=cid, reason="looks risky")
    assert ok and body["candidate"]["state"] == "rejected"
    ok, why = ask(session, "approve", candidate=cid, target="mock", robot="mocky", speed=speed)
    assert not ok and "cannot become 'approved'" in why

    ok, body = ask(session, "revalidate", candidate=cid)
    assert (
        ok and body["candidate"]["state"] == "validating" and body["candidate"]["verdict"] is None
    )
    assert body["candidate"]["speeds"] == []  # the old verdicts per speed are gone too
    ok, why = ask(session, "approve", candidate=cid, target="mock", robot="mocky", speed=speed)
    assert not ok  # not validated again yet


def test_garbage_to_a_gate_verb_is_refused_and_the_gate_keeps_serving(served_run):
    _, session, _ = served_run
    key = RUN_GATE.build(run="grun", verb="approve")
    (reply,) = list(session.get(key, payload=b"\x00\x01garbage", timeout=30))
    assert reply.err is not None and "not MessagePack" in decode_error(reply.err.payload.to_bytes())
    assert ask(session, "list")[0]


def test_outcomes_from_a_bridge_are_stored_with_the_candidate(served_run):
    from models.wire.keys import ROBOT_OUTCOME
    from models.wire.robot_protocol import Outcome
    from models.wire.tracking import Summary

    db, session, updates = served_run
    cid, speed = next(
        (c, s["speed"])
        for c, v in latest(updates).items()
        for s in v["speeds"]
        if s["verdict"] == "validated" and s["speed"] <= 0.5
    )
    ok, body = ask(session, "approve", candidate=cid, target="mock", speed=speed, robot="mocky")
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
            speed,
            state,
            progress,
            "torso past 45 deg" if state == "fell" else "",
            1.0,
            Summary(duration_s=2.0),
            ticket=body["ticket"]["nonce"],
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
    from models.wire.robot_protocol import Outcome
    from models.wire.tracking import Summary

    db, session, updates = served_run
    cid, speed = next(
        (c, s["speed"])
        for c, v in latest(updates).items()
        for s in v["speeds"]
        if s["verdict"] == "validated" and s["speed"] <= 0.5
    )
    ok, body = ask(session, "approve", candidate=cid, target="mock", speed=speed, robot="away")
    assert ok, body
    nonce = body["ticket"]["nonce"]
    kept = Outcome(
        "late1",
        "away",
        cid,
        "0" * 64,
        "mock",
        speed,
        "aborted",
        0.4,
        "e-stop",
        1.0,
        Summary(),
        nonce,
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


def test_the_speed_ramp_opens_per_robot_on_transfers_through_the_gate_verbs(served_run):
    """Through the real verbs and the outcome key: a robot's next speed only after a
    transfer at the previous one there; another robot starts at the bottom; a fall on
    the robot closes the step again; a ticket names the robot it is for."""
    from models.wire.keys import ROBOT_OUTCOME
    from models.wire.robot_protocol import Outcome
    from models.wire.tracking import Summary

    db, session, updates = served_run
    cid = next(
        c
        for c, v in latest(updates).items()
        if {s["speed"] for s in v["speeds"] if s["verdict"] == "validated"} >= {0.25, 0.3}
    )
    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=0.3, robot="r1")
    assert not ok and "not yet open on r1's ramp" in why and "run it at 0.25 first" in why
    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=0.3)
    assert not ok and "name the robot" in why
    ok, body = ask(session, "approve", candidate=cid, target="mock", speed=0.25, robot="r1")
    assert ok, body
    assert body["ticket"]["robot"] == "r1"
    motion_hash = body["ticket"]["motion_hash"]
    tickets = {0.25: body["ticket"]["nonce"]}

    def report(execution: str, speed: float, state: str) -> None:
        out = Outcome(
            execution, "r1", cid, motion_hash, "mock", speed, state, 1.0, "", 1.0, Summary(),
            tickets[speed],
        )  # fmt: skip
        session.put(ROBOT_OUTCOME.build(robot="r1", execution=execution), out.encode())
        deadline = time.monotonic() + 30
        while True:  # stored, and the candidate moved on to the outcome's state
            with sqlite3.connect(db) as con:
                row = con.execute("SELECT state FROM executions WHERE id = ?", (execution,))
                now = con.execute("SELECT state FROM candidates WHERE id = ?", (cid,))
                if row.fetchone() == (state,) and now.fetchone() == (state,):
                    return
            assert time.monotonic() < deadline, f"{execution} never reached the store"
            time.sleep(0.05)

    report("r1-a", 0.25, "transferred")
    ok, body = ask(session, "approve", candidate=cid, target="mock", speed=0.3, robot="r1")
    assert ok, body
    tickets[0.3] = body["ticket"]["nonce"]
    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=0.3, robot="r2")
    assert not ok and "not yet open on r2's ramp" in why
    report("r1-b", 0.3, "fell")
    ok, why = ask(session, "approve", candidate=cid, target="mock", speed=0.3, robot="r1")
    assert not ok and "fell at 0.3" in why
