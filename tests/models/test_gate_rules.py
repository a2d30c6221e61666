"""The gate's rules without any process: the state machine, the verdicts, the tickets."""

from __future__ import annotations

import itertools
import os
import secrets
import stat
import threading
from dataclasses import replace

import pytest

from models.errors import InputError
from models.gate.lifecycle import STATES, TRANSITIONS, GateError, check
from models.gate.rules import RANGES, Perturbation, Thresholds, classify, outcome
from models.gate.tickets import (
    MAX_TTL_S,
    Ticket,
    TicketError,
    UsedNonces,
    load_key,
    load_or_create_key,
    sign,
    verify,
)
from models.motion.speed import Playback
from models.task.episode import Episode

KEY = bytes(range(32))
HASH = "ab" * 32
#: A ticket's robot and run, and the playback it names.
ON = {"robot": "r1", "run": "run1"}
PLAY = Playback(5.0, 0.25, 1.0)


def ep(fitness=600.0, fell=False, tilt=10.0, ball=0.2) -> Episode:
    return Episode(
        "mujoco",
        fitness,
        5.0 if not fell else 1.0,
        fell,
        "tilt" if fell else "",
        ball,
        0.0,
        tilt,
        100,
        0.1,
    )


@pytest.mark.parametrize(("state", "to"), list(itertools.product(STATES, STATES)))
def test_every_transition_is_either_allowed_or_refused_with_a_reason(state, to):
    verdict = "validated"
    if to in TRANSITIONS[state]:
        check(state, to, verdict)
    else:
        with pytest.raises(GateError, match=f"state {state!r} cannot become {to!r}"):
            check(state, to, verdict)


@pytest.mark.parametrize("state", ["validated", "approved", "transferred", "fell", "aborted"])
@pytest.mark.parametrize("verdict", [None, "marginal", "unstable"])
def test_approval_needs_a_validated_verdict(state, verdict):
    with pytest.raises(GateError, match="only a validated candidate can be approved"):
        check(state, "approved", verdict)


def test_no_path_reaches_approved_without_passing_validated():
    # Search every path of the machine from "evolved": "approved" is first reached only
    # from "validated" (later re-approvals come back from approved or an outcome).
    seen, frontier = {"evolved"}, ["evolved"]
    while frontier:
        s = frontier.pop()
        for t in TRANSITIONS[s]:
            if t == "approved":
                assert s in {"validated", "approved", "transferred", "fell", "aborted"}
            if t not in seen and t != "approved":
                seen.add(t)
                frontier.append(t)
    assert "approved" not in seen  # unreachable without going through validated first
    assert "validated" in seen


def test_executing_ends_only_in_an_outcome():
    assert TRANSITIONS["executing"] == {"transferred", "fell", "aborted"}
    with pytest.raises(GateError):
        check("executing", "rejected", "validated")


T = Thresholds(trials=5, unstable_fraction=0.5, instability_tilt_deg=30, hold_ratio=0.6)


@pytest.mark.parametrize(
    ("trials", "verdict"),
    [
        ([ep()] * 5, "validated"),
        ([ep(fell=True)] + [ep()] * 4, "marginal"),
        ([ep(fell=True)] * 2 + [ep()] * 3, "marginal"),
        ([ep(fell=True)] * 3 + [ep()] * 2, "unstable"),
        ([ep(fell=True)] * 5, "unstable"),
        ([ep(tilt=35)] + [ep()] * 4, "marginal"),
        ([ep(fitness=300)] * 5, "marginal"),
        ([ep(fitness=300)] * 2 + [ep()] * 3, "validated"),
    ],
)
def test_verdicts_on_constructed_trials(trials, verdict):
    result = classify(600.0, trials, T)
    assert result.verdict == verdict
    assert result.trials == 5 and result.falls == sum(e.fell for e in trials)


def test_a_transfer_is_a_stand_and_a_forward_kick_of_half_the_prediction():
    assert outcome(ep(fell=True, ball=2.0), 1.0) == "fell"
    assert outcome(ep(ball=0.5), 1.0) == "transferred"
    assert outcome(ep(ball=0.49), 1.0) == "no_kick"
    assert outcome(ep(ball=0.0), 0.0) == "no_kick", "standing still is no kick"
    assert outcome(ep(ball=0.01), -0.2) == "transferred"


def test_a_motion_that_does_not_kick_unperturbed_is_marginal():
    still = classify(600.0, [ep(ball=0.0)] * 5, T, predicted_ball_dx=0.0)
    assert still.verdict == "marginal"
    assert still.reason == "no kick: the unperturbed trial moves the ball 0.00 m"


def test_engines_that_disagree_on_the_kick_make_it_marginal():
    trials = [ep(ball=0.3)] * 5
    agree = classify(600.0, trials, T, predicted_ball_dx=0.3, primary_ball_dx=0.5)
    assert agree.verdict == "validated"
    apart = classify(600.0, trials, T, predicted_ball_dx=0.3, primary_ball_dx=0.7)
    assert apart.verdict == "marginal"
    assert apart.reason == (
        "the engines disagree on the kick: the unperturbed trial moves the ball 0.30 m, "
        "the primary engine 0.70 m"
    )


def test_a_kick_that_does_not_hold_under_the_envelope_is_marginal():
    weak = [ep(ball=0.3)] + [ep(ball=0.1)] * 3 + [ep(ball=0.3)]
    assert classify(600.0, weak, T).verdict == "validated"  # no prediction: no kick rule
    held = classify(600.0, weak, T, predicted_ball_dx=0.2)
    assert held.verdict == "validated"
    lost = classify(600.0, weak, T, predicted_ball_dx=0.3)
    assert lost.verdict == "marginal"
    assert lost.reason == (
        "the kick does not hold: median ball travel 0.10 m is below 50% of the unperturbed 0.30 m"
    )


def test_trial_perturbations_are_seeded_per_candidate_and_trial_and_in_range():
    p = Perturbation()
    a = [p.trial("c1", 0, k) for k in range(5)]
    assert a == [p.trial("c1", 0, k) for k in range(5)]
    assert a != [p.trial("c2", 0, k) for k in range(5)]
    assert len({s.friction for s in a}) == 5
    for s in a:
        for name in RANGES:
            lo, hi = getattr(p, name)
            assert lo <= getattr(s, name) <= hi, name
        assert max(map(abs, s.ball_offset)) <= p.ball_offset
        assert p.floor_stiffness[0] <= s.floor_stiffness <= p.floor_stiffness[1]
        assert 0.0 <= s.floor_tilt <= p.floor_tilt
        assert (s.mass_jitter, s.com_jitter) == (p.mass_jitter, p.com_jitter)


def test_trials_take_the_friction_cones_in_turn_and_none_keeps_the_engines_own():
    cones = [Perturbation().trial("c1", 0, k).friction_cone for k in range(1, 6)]
    assert cones == ["elliptic", "pyramidal", "elliptic", "pyramidal", "elliptic"]
    own = Perturbation(friction_cones=())
    assert {own.trial("c1", 0, k).friction_cone for k in range(1, 6)} == {""}
    # the other draws are the same whichever cones the trials take
    assert own.trial("c1", 0, 2) == replace(Perturbation().trial("c1", 0, 2), friction_cone="")


def test_a_signed_ticket_verifies_for_exactly_its_motion_target_and_speed():
    t = sign(KEY, HASH, "c1", "mock", PLAY, **ON, ttl_s=60, now=1000.0)
    verify(KEY, t, HASH, "mock", 0.25, "r1", now=1059.0)
    assert t.playback == PLAY
    cases = [
        (dict(now=1060.0), "expired"),
        (dict(motion_hash="cd" * 32), "another motion"),
        (dict(target="nao"), "target 'mock', not 'nao'"),
        (dict(speed=0.5), "speed 0.25, not 0.5"),
        (dict(robot="r2"), "robot 'r1', not 'r2'"),
        (dict(key=bytes(32)), "does not verify"),
        (dict(now=1000.0 - MAX_TTL_S), "lives at most"),
    ]
    for change, reason in cases:
        kw = {
            "key": KEY,
            "motion_hash": HASH,
            "target": "mock",
            "speed": 0.25,
            "robot": "r1",
            "now": 1001.0,
        } | change
        with pytest.raises(TicketError, match=reason):
            verify(
                kw["key"], t, kw["motion_hash"], kw["target"], kw["speed"], kw["robot"], kw["now"]
            )
    with pytest.raises(InputError, match="at most 600 s"):
        sign(KEY, HASH, "c1", "mock", PLAY, **ON, ttl_s=86_400)
    with pytest.raises(InputError, match="robot must not be empty"):
        sign(KEY, HASH, "c1", "mock", PLAY, robot="", run="run1")


@pytest.mark.parametrize(
    "field",
    [
        "motion_hash",
        "candidate",
        "target",
        "robot",
        "run",
        "speed",
        "episode_s",
        "settle_s",
        "expires",
        "nonce",
    ],
)
def test_any_altered_field_breaks_the_signature(field):
    t = sign(KEY, HASH, "c1", "mock", PLAY, **ON, ttl_s=60, now=1000.0)
    altered = {
        "motion_hash": "cd" * 32,
        "candidate": "c2",
        "target": "nao",
        "robot": "r2",
        "run": "run2",
        "speed": 0.5,
        "episode_s": 60.0,
        "settle_s": 0.0,
        "expires": t.expires + 300,
        "nonce": "00" * 16,
    }[field]
    forged = Ticket.from_dict(t.to_dict() | {field: altered})
    with pytest.raises(TicketError, match="does not verify"):
        verify(KEY, forged, forged.motion_hash, forged.target, forged.speed, forged.robot, 1001.0)


def test_a_ticket_is_single_use_even_across_restarts(tmp_path):
    path = tmp_path / "used.json"
    t = sign(KEY, HASH, "c1", "mock", PLAY, **ON)
    UsedNonces(path).claim(t)
    with pytest.raises(TicketError, match="already used"):
        UsedNonces(path).claim(t)  # a new instance reads what the first one wrote
    UsedNonces(path).claim(sign(KEY, HASH, "c1", "mock", PLAY, **ON))


def test_bad_ticket_maps_are_refused_by_field():
    t = sign(KEY, HASH, "c1", "mock", PLAY, **ON).to_dict()
    with pytest.raises(TicketError, match="fields must be"):
        Ticket.from_dict({k: v for k, v in t.items() if k != "nonce"})
    with pytest.raises(TicketError, match="ticket speed"):
        Ticket.from_dict(t | {"speed": "fast"})


def test_a_key_being_created_is_not_there_until_it_is_whole(tmp_path, monkeypatch):
    """The evolver creates the key while an operator (or a test) waits for the file to
    copy it to the bridge: the file must not appear before the key is in it."""
    path = tmp_path / "kick.db.ticket-key"
    drawing, release = threading.Event(), threading.Event()
    draw = secrets.token_hex

    def slow_draw(n: int) -> str:
        drawing.set()
        release.wait(10)
        return draw(n)

    monkeypatch.setattr(secrets, "token_hex", slow_draw)
    made: list[bytes] = []
    creator = threading.Thread(target=lambda: made.append(load_or_create_key(path)))
    creator.start()
    assert drawing.wait(10)
    seen_early = path.exists()
    release.set()
    creator.join(10)
    assert not seen_early, "the key file was visible before its key was written"
    assert made == [load_key(path)] and len(made[0]) == 32
    assert [f.name for f in tmp_path.iterdir()] == [path.name]  # no temporary file left


def test_the_key_file_is_created_private_and_refused_when_readable(tmp_path):
    path = tmp_path / "k" / "ticket.key"
    key = load_or_create_key(path)
    assert len(key) == 32 and load_or_create_key(path) == key
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    os.chmod(path, 0o644)
    with pytest.raises(Exception, match="must not be readable by others"):
        load_key(path)
