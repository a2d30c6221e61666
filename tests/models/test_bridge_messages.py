"""models.wire.robot_protocol: the bridge's messages round-trip, and every bad one is refused by name.

"Decoding never raises anything but MessageError" (models/wire.py) holds here too: a
bridge turns any bad payload into one refusal and keeps serving, so the fuzz tests feed
every decoder arbitrary MessagePack and edited valid messages.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import replace

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.gate.tickets import sign
from models.motion.keyframes import sample_kick
from models.motion.speed import Playback
from models.wire.codec import MessageError
from models.wire.robot_protocol import (
    REFUSAL_CODES,
    Accepted,
    Estop,
    EstopAck,
    ExecuteRequest,
    Heartbeat,
    Outcome,
    Refused,
    RobotState,
)
from models.wire.tracking import Summary, Trajectory

FAST = settings(max_examples=60, deadline=None, database=None)
KEY = bytes(range(32))
KINDS = {
    RobotState: "state",
    ExecuteRequest: "execute",
    Accepted: "accepted",
    Refused: "refused",
    Outcome: "outcome",
    Estop: "estop",
    EstopAck: "estop_ack",
    Heartbeat: "heartbeat",
}
angles = st.lists(st.floats(-3, 3), min_size=24, max_size=24)


def state(**change) -> RobotState:
    fields = {
        "robot": "mock1",
        "target": "mock",
        "time": 1.7e9,
        "seq": 3,
        "connected": True,
        "joints": [0.1] * 24,
        "stiffness": [1.0] * 24,
        "imu": [0.01, 0.1],
        "tilt": 5.8,
        "fallen": False,
        "busy": True,
        "execution": "abc",
        "progress": 0.25,
        "heartbeat_age": 0.05,
        "max_speed": 0.5,
    }
    return RobotState(**{**fields, **change})


def request() -> ExecuteRequest:
    m = sample_kick()
    return ExecuteRequest(
        m,
        sign(KEY, m.content_hash(), "c7", "mock", Playback(5.0, 0.5), robot="r1", run="run1"),
        "mock",
        0.5,
    )


def edited(message, **change) -> bytes:
    data = msgpack.unpackb(message.encode())
    for key, value in change.items():
        if value is ...:
            del data[key]
        else:
            data[key] = value
    return msgpack.packb(data)


def outcome(with_trajectory: bool) -> Outcome:
    trajectory = Trajectory([0.0, 0.1], [[0.0] * 24, [0.1] * 24], [[0.0] * 24, [0.2] * 24], [5, 6])
    summary = Summary(
        2.0, 200, 0.01, 0.05, [0.01] * 24, 9.5, trajectory if with_trajectory else None
    )
    return Outcome("e1", "mock1", "c7", "ab" * 32, "mock", 0.5, "fell", 0.4, "tilt", 1.7e9, summary)


@given(joints=angles, stiffness=angles, connected=st.booleans(), seq=st.integers(0, 2**40))
@FAST
def test_state_round_trips(joints, stiffness, connected, seq):
    s = state(joints=joints, stiffness=stiffness, connected=connected, seq=seq)
    assert RobotState.decode(s.encode()) == s


def test_a_disconnected_state_has_empty_lists():
    s = state(connected=False, joints=[], stiffness=[], imu=[])
    assert RobotState.decode(s.encode()) == s


def test_execute_request_round_trips_with_its_motion_and_ticket():
    r = request()
    back = ExecuteRequest.decode(r.encode())
    assert back.motion == r.motion and back.ticket == r.ticket
    assert (back.target, back.speed) == ("mock", 0.5)


@pytest.mark.parametrize("final", [False, True])
def test_outcome_round_trips_with_and_without_its_trajectory(final):
    o = outcome(final)
    assert Outcome.decode(o.encode()) == o
    assert o.final and Outcome.decode(o.encode()).summary.trajectory == o.summary.trajectory


@pytest.mark.parametrize("ball", [None, 0.0, 1.25, -0.3])
def test_an_outcome_carries_the_ball_travel_or_says_nobody_measured_it(ball):
    o = outcome(True)
    o = replace(o, summary=replace(o.summary, ball_m=ball))
    assert Outcome.decode(o.encode()).summary.ball_m == ball
    older = msgpack.unpackb(o.encode())
    del older["summary"]["ball_m"]  # a bridge from before it measured
    assert Outcome.decode(msgpack.packb(older)).summary.ball_m is None
    for bad in ("far", float("nan"), 1e3, True):
        data = msgpack.unpackb(o.encode())
        data["summary"]["ball_m"] = bad
        with pytest.raises(MessageError, match="ball_m"):
            Outcome.decode(msgpack.packb(data))


def test_small_messages_round_trip():
    for m in (
        Accepted("e1", "mock1", "c7", 0.5, 10.0),
        Refused("ticket", "ticket has expired"),
        Estop("op", "hand slipped"),
        EstopAck("mock1", True, "e1"),
        Heartbeat("op", 12),
    ):
        assert type(m).decode(m.encode()) == m


def test_a_refusal_code_must_be_known():
    with pytest.raises(ValueError, match="refusal code"):
        Refused("because", "no")
    assert "ticket" in REFUSAL_CODES


@pytest.mark.parametrize(
    ("payload", "expected"),
    [
        (edited(request(), motion=...), "missing field 'motion'"),
        (edited(request(), ticket=...), "missing field 'ticket'"),
        (edited(request(), speed=0.0), "'speed' must be above 0"),
        (edited(request(), speed=1.5), "'speed' = 1.5 is outside"),
        (edited(request(), speed=math.nan), "'speed' must be a finite number"),
        (edited(request(), target="pepper"), "'target' = 'pepper' is not one of"),
        (edited(request(), kind="state"), "expected a 'execute' message"),
        (edited(request(), ticket={"nonce": "x"}), "execute.ticket: fields must be"),
        (edited(request(), ticket={**request().ticket.to_dict(), "speed": "fast"}), "speed"),
    ],
)
def test_bad_execute_requests_name_the_field(payload, expected):
    with pytest.raises(MessageError, match=expected):
        ExecuteRequest.decode(payload)


def test_binary_keys_inside_the_motion_or_ticket_are_refused_not_tripped_on():
    for field in ("motion", "ticket"):
        data = msgpack.unpackb(request().encode())
        data[field][b"format"] = 1
        # models.wire.codec may refuse them first, for every message; either way, by name.
        with pytest.raises(
            MessageError, match=f"'{field}' must have only text keys|key must be text"
        ):
            ExecuteRequest.decode(msgpack.packb(data))


def test_a_long_refusal_is_cut_so_that_it_still_decodes():
    long = Refused("malformed", "x" * 50_000)
    assert len(long.reason) == 2000 and long.reason.endswith("...")
    assert Refused.decode(long.encode()) == long


def test_a_motion_outside_the_limits_is_refused_naming_joint_and_keyframe():
    data = msgpack.unpackb(request().encode())
    data["motion"]["keyframes"][2][10] = 3.0  # LKneePitch
    with pytest.raises(MessageError, match=r"execute.motion: keyframe 3, joint LKneePitch"):
        ExecuteRequest.decode(msgpack.packb(data))


@pytest.mark.parametrize(
    ("payload", "expected"),
    [
        (edited(state(), joints=[0.0] * 23), "'joints' must have 24 numbers"),
        (edited(state(), joints=[0.0] * 25), "'joints' must be a list of at most 24"),
        (
            edited(state(), stiffness=[0.0] * 23 + [math.inf]),
            r"state.stiffness: field '23' must be a finite",
        ),
        (edited(state(), imu=[0.0]), "'imu' must be"),
        (edited(state(), busy="yes"), "'busy' must be true or false"),
        (edited(state(), seq=-1), "'seq' = -1 is outside"),
        (edited(state(), tilt=200.0), "'tilt' = 200.0 is outside"),
    ],
)
def test_bad_states_name_the_field(payload, expected):
    with pytest.raises(MessageError, match=expected):
        RobotState.decode(payload)


def test_bad_outcomes_name_the_field():
    o = outcome(True)
    with pytest.raises(MessageError, match="'state' = 'won' is not one of"):
        Outcome.decode(edited(o, state="won"))
    data = msgpack.unpackb(o.encode())
    data["summary"]["trajectory"]["tilt"] = [1.0]
    with pytest.raises(MessageError, match="'tilt' must have one value per time"):
        Outcome.decode(msgpack.packb(data))
    data["summary"]["trajectory"]["tilt"] = [1.0, 2.0]
    data["summary"]["trajectory"]["measured"][1] = [0.0] * 3
    with pytest.raises(MessageError, match=r"trajectory.measured: field '1' must have 24"):
        Outcome.decode(msgpack.packb(data))


def test_bad_small_messages_name_the_field():
    with pytest.raises(MessageError, match="'seq' must be an integer"):
        Heartbeat.decode(edited(Heartbeat("op", 1), seq="one"))
    with pytest.raises(MessageError, match="'operator' must be a string"):
        Estop.decode(edited(Estop("op", "x"), operator=7))
    with pytest.raises(MessageError, match="'code' = 'nope' is not one of"):
        Refused.decode(edited(Refused("busy", "x"), code="nope"))


msgpack_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats()
    | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=10), inner),
    max_leaves=20,
)


@given(body=st.dictionaries(st.text(max_size=12), msgpack_values, max_size=8), v=st.just(1))
@FAST
def test_decoders_raise_only_message_errors_on_arbitrary_maps(body, v):
    for decoder, kind in KINDS.items():
        payload = msgpack.packb({**body, "v": v, "kind": kind})
        with contextlib.suppress(MessageError):
            decoder.decode(payload)


@given(junk=st.binary(max_size=200))
@FAST
def test_decoders_raise_only_message_errors_on_arbitrary_bytes(junk):
    for decoder in KINDS:
        with pytest.raises(MessageError):
            decoder.decode(junk)
