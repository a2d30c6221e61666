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
from short_run import RAMP_GATE, SHORT_RUN

from evolver.gate.ceiling import ceiling, ceiling_text
from evolver.gate.rejudge import copy_for
from evolver.gate.study import judged_plays
from evolver.gate.tables import GateStore
from evolver.store import RunStore
from models.errors import InputError
from models.gate.tickets import Ticket, load_key, verify
from models.motion.keyframes import Motion
from models.runconfig import RunConfig
from models.task.scenario import Scenario
from models.wire.candidates import CandidateView, GateReply, GateRequest
from models.wire.evaluation import decode_error
from models.wire.keys import RUN_CANDIDATE, RUN_GATE
from runtime.zenoh_cli import free_endpoint

BIN = Path(sys.executable).parent
RUN = SHORT_RUN + RAMP_GATE
#: The served evolver of each run store, for a test that needs the store to itself.
EVOLVERS: dict[Path, subprocess.Popen] = {}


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
    EVOLVERS[db] = proc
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
        if EVOLVERS.pop(db).returncode is None:  # not stopped by the test
            stop_evolver(proc)


def stop_evolver(proc: subprocess.Popen) -> None:
    """Stop a served evolver (SIGTERM), reading what it wrote, so the store has no writer."""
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
    views = _latest(updates)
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


def listed_json(db: Path) -> list[dict]:
    listed = subprocess.run(
        [str(BIN / "dualsim-gate"), "list", "--db", str(db), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert listed.returncode == 0, listed.stderr
    return json.loads(listed.stdout)


def studied_json(db: Path, *args: str) -> dict:
    """``dualsim-gate study --json`` at speed 0.25 on one local worker per family."""
    study = gate_cli("study", "--db", str(db), "--json", "--speed", "0.25", *args)
    assert study.returncode == 0, study.stderr
    return json.loads(study.stdout)


def gate_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(BIN / "dualsim-gate"), *args, "--local-workers", "1", "-l", "tcp/127.0.0.1:17765"],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )


def test_gate_cli_offline_and_the_study(tmp_path, served_run):
    db, _session, _ = served_run
    candidates = listed_json(db)
    assert candidates and all("trials" in c and "verdict" in c for c in candidates)
    own = tmp_path / "my-nao.toml"  # a user's own reality file, beside a shipped one
    own.write_text(
        'format = "dualsim.reality/1"\nname = "my-nao"\nengine = "mujoco"\n'
        "[servo]\nstiffness_scale = 0.8\n[contacts]\nrobot_ground = 0.6\n"
    )
    # A study stores its plays: not while the evolver, the store's one writer, holds it.
    refused = subprocess.run(
        [
            *(str(BIN / "dualsim-gate"), "study", "--db", str(db), "--speed", "0.25"),
            *("--reality", str(own), "-l", free_endpoint()),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert refused.returncode == 2 and "in use by another evolver" in refused.stderr
    stop_evolver(EVOLVERS[db])
    result = studied_json(db, "--repeats", "2", "--reality", str(own), "--reality", "soft-foam-mat")
    rows = result["rows"]
    names = ("my-nao", "soft-foam-mat")
    assert {(r["reality"], r["speed"]) for r in rows} == {(n, 0.25) for n in names}
    assert all(
        set(r) == {"reality", "speed", "verdict", "transferred", "no_kick", "fell"} for r in rows
    )
    for cell in result["pooled"]:
        for group in ("validated", "rejected"):
            r = cell[group]
            if r["total"]:
                lo, hi = r["ci95"]
                assert lo <= r["rate"] <= hi and r["rate"] == r["hits"] / r["total"]
    after = listed_json(db)
    judged = [sum(1 for c in cs if c["verdict"]) for cs in (candidates, after)]
    (top,) = result["ceiling"]  # what no gate could beat, from the same plays
    assert top["speed"] == 0.25 and 0 <= top["validated"] <= top["candidates"]
    assert judged[0] <= top["candidates"] <= judged[1]
    outcomes = ("transferred", "no_kick", "fell")
    counted = [sum(r[o] for r in rows if r["reality"] == n for o in outcomes) for n in names]
    for n in counted:  # every judged candidate twice on each reality
        assert 2 * judged[0] <= n <= 2 * judged[1]
    played = sum(counted) + result["unjudged_episodes"]
    assert 2 * 2 * len(candidates) <= played <= 2 * 2 * len(after)

    # Again on one reality, once each: the table is that study's, its plays replace the
    # two earlier ones of each candidate there.
    rows = studied_json(db, "--repeats", "1", "--reality", "soft-foam-mat")["rows"]
    assert {r["reality"] for r in rows} == {"soft-foam-mat"}
    last = listed_json(db)
    assert judged[0] <= sum(r[o] for r in rows for o in outcomes) <= len(last)


def test_an_ablation_plays_each_difference_left_out_as_a_study_of_that_file_would(
    tmp_path, served_run
):
    db, _session, _ = served_run
    head = 'format = "dualsim.reality/1"\nname = "{}"\nengine = "mujoco"\nseed = 2\n'
    contacts = "[contacts]\nrobot_ground = 0.5\n"
    own = tmp_path / "my-nao.toml"
    own.write_text(
        head.format("my-nao") + "[servo]\nstiffness_scale = 0.6\ntorque_scale = 0.7\n" + contacts
    )
    bare = tmp_path / "bare.toml"  # what "without [servo]" should be, written by hand
    bare.write_text(head.format("bare") + contacts)

    refused = gate_cli("ablate", str(own), "--db", str(db), "--speed", "0.4")
    assert refused.returncode == 2
    assert "--speed 0.4: the gate judges only 0.25, 0.3, 0.5, 1" in refused.stderr

    done = gate_cli("ablate", str(own), "--db", str(db), "--speed", "0.25", "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert (result["reality"], result["repeats"]) == ("my-nao", 1)
    assert [(v["label"], v["left_out"]) for v in result["variants"]] == [
        ("as it is", []),
        ("without [servo]", ["servo.stiffness_scale", "servo.torque_scale"]),
        ("without servo.stiffness_scale", ["servo.stiffness_scale"]),
        ("without servo.torque_scale", ["servo.torque_scale"]),
        ("without [contacts]", ["contacts.robot_ground"]),
    ]
    for v in result["variants"]:
        outcomes = [p["outcome"] for p in v["plays"]]
        assert v["all"]["total"] == len(outcomes) >= 2 and v["speed"] == 0.25
        assert v["all"]["hits"] == outcomes.count("transferred")
    # Nothing of it is stored: the study table knows no ablation.
    with RunStore(db) as store:
        assert GateStore(store).studies() == []

    stop_evolver(EVOLVERS[db])  # a study stores its plays: the store to itself
    studied_json(db, "--repeats", "1", "--reality", str(bare))
    with RunStore(db) as store:
        plays, _ = judged_plays(GateStore(store), {("bare", 0.25)})
    by_hand = {p.candidate: (p.outcome, p.ball_dx) for p in plays}
    whole, ablated = (
        {p["candidate"]: (p["outcome"], p["ball_dx"]) for p in v["plays"]}
        for v in result["variants"][:2]
    )
    common = sorted(set(by_hand) & set(ablated))
    assert len(common) >= 2
    assert [ablated[c] for c in common] == [by_hand[c] for c in common]
    assert [whole[c] for c in common] != [by_hand[c] for c in common]  # the servo mattered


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
    refused = gate_cli("rejudge", "--db", str(db), "--run-file", str(other), "--into", str(into))
    assert refused.returncode == 2 and "run.population = 12" in refused.stderr
    same = tmp_path / "same.toml"
    same.write_text(RUN)
    refused = gate_cli("rejudge", "--db", str(db), "--run-file", str(same), "--into", str(into))
    assert refused.returncode == 2 and "nothing to rejudge" in refused.stderr
    assert not into.exists()

    fewer = tmp_path / "fewer.toml"  # two of the run's four speeds
    fewer.write_text(RUN.replace("0.25, 0.3, 0.5, 1.0", "0.25, 1.0"))
    nowhere = tmp_path / "no" / "x.db"
    refused = gate_cli("rejudge", "--db", str(db), "--run-file", str(fewer), "--into", str(nowhere))
    assert refused.returncode == 2 and f"{nowhere.parent}: no such folder" in refused.stderr
    done = gate_cli(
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
    refused = gate_cli("rejudge", "--db", str(db), "--run-file", str(fewer), "--into", str(into))
    assert refused.returncode == 2 and "exists" in refused.stderr


def test_the_ceiling_is_the_most_candidates_any_gate_could_validate_at_90_percent():
    rates = {"a": (10, 10), "b": (9, 10), "c": (7, 10), "d": (1, 10), "e": (0, 10)}
    assert ceiling(rates) == {
        "candidates": 5,
        "validated": 2,
        "validated_rate": 0.95,
        "rejected_rate": pytest.approx(8 / 30),
    }
    assert ceiling({"a": (8, 10)})["validated"] == 0
    # unequal plays: A with two candidates played once beats A with C
    uneven = ceiling({"A": (20, 20), "C": (16, 20), "D1": (0, 1), "D2": (0, 1)})
    assert uneven["validated"] == 3 and uneven["validated_rate"] == pytest.approx(20 / 22)
    assert (
        ceiling_text(ceiling(rates))
    ) == "at most 2 of 5 candidates (40%) transfer 95%; the other 3 transfer 27%"


def test_outcomes_from_a_bridge_are_stored_with_the_candidate(served_run):
    from models.wire.keys import ROBOT_OUTCOME
    from models.wire.robot_protocol import Outcome, Summary

    db, session, updates = served_run
    cid, speed = next(
        (c, s["speed"])
        for c, v in _latest(updates).items()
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
    from models.wire.robot_protocol import Outcome, Summary

    db, session, updates = served_run
    cid, speed = next(
        (c, s["speed"])
        for c, v in _latest(updates).items()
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
    from models.wire.robot_protocol import Outcome, Summary

    db, session, updates = served_run
    cid = next(
        c
        for c, v in _latest(updates).items()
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
