"""A robot's next play, served by the evolver on ``gate/suggest`` and printed by
``dualsim-gate suggest``: its outcomes come in as a bridge sends them (ball travel
measured, or measured by hand on ``gate/measure``), a fall takes the kick out of the
search, a long kick stops it."""

from __future__ import annotations

import json
import subprocess
import time
import uuid

import pytest
import zenoh
from served_run import BIN, EVOLVERS, ask, listed_json, stop_evolver

from models.wire.evaluation import decode_error
from models.wire.keys import ROBOT_OUTCOME, RUN_GATE
from models.wire.robot_protocol import Outcome
from models.wire.suggestion import Measurement, SuggestReply, SuggestRequest
from models.wire.tracking import Summary
from runtime.zenoh_cli import free_endpoint

pytestmark = pytest.mark.world
ROBOT = "r1"


def suggested(session: zenoh.Session, payload: bytes) -> tuple[bool, object]:
    key = RUN_GATE.build(run="grun", verb="suggest")
    (reply,) = list(session.get(key, payload=payload, timeout=30))
    if reply.ok is not None:
        return True, SuggestReply.decode(reply.ok.payload.to_bytes())
    return False, decode_error(reply.err.payload.to_bytes())


def printed(db, *args: str, verb: str = "suggest") -> subprocess.CompletedProcess:
    """``dualsim-gate VERB --db DB ARGS`` (suggest: for the test's robot)."""
    robot = ("--robot", ROBOT) if verb == "suggest" else ()
    return subprocess.run(
        [str(BIN / "dualsim-gate"), verb, "--db", str(db), *robot, *args],
        capture_output=True,
        text=True,
        timeout=60,
    )


def play(session: zenoh.Session, cid: str, state: str, ball_m: float | None) -> str:
    """Approve ``cid`` for the robot at 0.25 and report its outcome as its bridge would."""
    ok, reply = ask(
        session, "approve", candidate=cid, target="mock", speed=0.25, operator="t", robot=ROBOT
    )
    assert ok, reply
    execution = uuid.uuid4().hex[:12]
    outcome = Outcome(
        execution, ROBOT, cid, reply["candidate"]["motion_hash"], "mock", 0.25, state, 1.0,
        "the robot fell" if state == "fell" else "", time.time(), Summary(ball_m=ball_m),
        reply["ticket"]["nonce"],
    )  # fmt: skip
    session.put(ROBOT_OUTCOME.build(robot=ROBOT, execution=execution), outcome.encode())
    return execution


def test_suggestions_follow_the_robots_own_outcomes(served_run):
    db, session, _ = served_run
    ok, first = suggested(session, SuggestRequest(ROBOT).encode())
    assert ok, first
    assert first.speed == 0.25 and first.plays == 0 and not first.stop and first.pool >= 2
    assert first.low_m <= first.travel_m <= first.high_m and 0 < first.p_fall < 0.2
    shown = printed(db, "--json")
    assert shown.returncode == 0, shown.stderr
    assert SuggestReply(**json.loads(shown.stdout)) == first
    assert f"play {first.candidate}" in printed(db).stdout

    play(session, first.candidate, "fell", None)
    deadline = time.monotonic() + 30
    while (after := suggested(session, SuggestRequest(ROBOT).encode())[1]).plays < 1:
        assert time.monotonic() < deadline, "the fall was not counted"
        time.sleep(0.2)
    assert after.candidate != first.candidate and not after.stop

    play(session, after.candidate, "transferred", 5.0)  # far past anything predicted
    deadline = time.monotonic() + 30
    while not (done := suggested(session, SuggestRequest(ROBOT).encode())[1]).stop:
        assert time.monotonic() < deadline, "the long kick did not stop the search"
        time.sleep(0.2)
    assert (done.plays, done.candidate, done.best_measured_m) == (2, after.candidate, 5.0)
    assert "is at least 90% of the best predicted" in done.why
    other = suggested(session, SuggestRequest("r2").encode())[1]  # another robot's search
    assert other.plays == 0 and not other.stop


def test_a_bad_suggest_request_is_refused_with_its_reason(served_run):
    db, session, _ = served_run
    ok, why = suggested(session, b"garbage")
    assert not ok and "suggest_request" in why
    ok, why = suggested(session, SuggestRequest(ROBOT, speed=0.4).encode())
    assert not ok and "the gate judges only 0.25, 0.3, 0.5, 1" in why
    assert suggested(session, SuggestRequest(ROBOT).encode())[0]  # it serves on
    refused = printed(db, "--speed", "0.4")
    assert refused.returncode == 2 and "the gate judges only" in refused.stderr


def measured(session: zenoh.Session, m: Measurement) -> tuple[bool, object]:
    key = RUN_GATE.build(run="grun", verb="measure")
    (reply,) = list(session.get(key, payload=m.encode(), timeout=30))
    if reply.ok is not None:
        return True, Measurement.decode(reply.ok.payload.to_bytes())
    return False, decode_error(reply.err.payload.to_bytes())


def test_a_ball_measured_by_hand_makes_a_play_count(served_run):
    """A NAO measures no ball: its play counts once the operator says how far it went."""
    _db, session, _ = served_run
    first = suggested(session, SuggestRequest(ROBOT).encode())[1]
    execution = play(session, first.candidate, "transferred", None)
    deadline = time.monotonic() + 30
    while measured(session, Measurement(ROBOT, execution, 0.7, "ann")) != (
        True,
        Measurement(ROBOT, execution, 0.7, "ann"),
    ):  # until the evolver has stored the outcome
        assert time.monotonic() < deadline, "the outcome was not stored"
        time.sleep(0.2)
    now = suggested(session, SuggestRequest(ROBOT).encode())[1]
    assert (now.plays, now.best_measured_m) == (1, 0.7)
    ok, why = measured(session, Measurement("r2", execution, 0.7))
    assert not ok and f"execution {execution} ran on 'r1', not 'r2'" in why
    ok, why = measured(session, Measurement(ROBOT, "nothing", 0.7))
    assert not ok and "no execution 'nothing' is stored" in why
    fell = play(session, now.candidate, "fell", None)
    deadline = time.monotonic() + 30
    while "only a play that stood" not in str(measured(session, Measurement(ROBOT, fell, 1.0))):
        assert time.monotonic() < deadline, "the fall was not stored"
        time.sleep(0.2)
    ok, why = measured(session, Measurement(ROBOT, execution, float("nan")))
    assert not ok and "ball_m" in why


def test_a_long_listing_is_chosen_and_counted(served_run):
    """``dualsim-gate list`` on a store of many: by state, validated speed, the best."""
    db, _session, _ = served_run
    every = listed_json(db)
    best = listed_json(db, "--validated-at", "0.25", "--top", "1")
    at = [c for c in every if any(s["speed"] == 0.25 and s["verdict"] == "validated"
                                  for s in c["speeds"])]  # fmt: skip
    assert [c["id"] for c in best] == [max(at, key=lambda c: c["fitness"])["id"]]
    counted = json.loads(printed(db, "--count", "--json", verb="list").stdout)
    assert counted["total"] == len(every) == sum(counted["by_state"].values())
    said = printed(db, "--count", "--state", "validated", verb="list").stdout
    assert said.startswith(f"{sum(c['state'] == 'validated' for c in every)} candidates")


def test_dualsim_gate_measure_goes_through_the_evolver_or_else_the_store(served_run, endpoint2):
    """(The served evolver listens on ``endpoint2``.)"""
    db, session, _ = served_run
    first = suggested(session, SuggestRequest(ROBOT).encode())[1]
    execution = play(session, first.candidate, "transferred", None)
    deadline = time.monotonic() + 30
    while (done := measure_cli(db, endpoint2, execution, "0.4")).returncode != 0:
        assert "no execution" in done.stderr, done.stderr  # until the outcome is stored
        assert time.monotonic() < deadline, "the outcome was not stored"
        time.sleep(0.2)
    assert json.loads(done.stdout)["ball_m"] == 0.4
    assert suggested(session, SuggestRequest(ROBOT).encode())[1].best_measured_m == 0.4
    stop_evolver(EVOLVERS[db])  # none answers now: it writes the store itself
    again = measure_cli(db, endpoint2, execution, "0.6")
    assert again.returncode == 0, again.stderr
    listed = printed(db, "--json")
    assert json.loads(listed.stdout)["best_measured_m"] == 0.6
    refused = measure_cli(db, endpoint2, "nothing", "0.6")
    assert refused.returncode == 2 and "no execution 'nothing' is stored" in refused.stderr


def measure_cli(db, evolver: str, execution: str, ball: str) -> subprocess.CompletedProcess:
    return printed(
        db, "--robot", ROBOT, "--execution", execution, "--ball", ball,
        *("-e", evolver, "-l", free_endpoint()), verb="measure",
    )  # fmt: skip
