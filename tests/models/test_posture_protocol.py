"""The posture command's messages: what the console sends and the bridge answers."""

from __future__ import annotations

import msgpack
import pytest

from models.errors import InputError
from models.wire.codec import MessageError
from models.wire.posture import NAOQI_POSTURES, PostureDone, PostureRequest


@pytest.mark.parametrize("posture", NAOQI_POSTURES)
def test_every_naoqi_posture_round_trips(posture):
    r = PostureRequest("posture", posture, 0.25, "ada")
    assert PostureRequest.decode(r.encode()) == r
    assert r.describe() == f"{posture} at speed 0.25"


def test_wake_and_rest_need_no_posture_and_the_done_reply_round_trips():
    assert PostureRequest.decode(PostureRequest("wake").encode()).describe() == "wake"
    done = PostureDone("mock", "posture", "StandInit", True, "StandInit")
    assert PostureDone.decode(done.encode()) == done


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"command": "dance"}, "posture.command: 'dance' is not one of"),
        ({"command": "posture", "posture": "Headstand"}, "posture.posture: 'Headstand'"),
        ({"command": "posture"}, "posture.posture: '' is not one of"),
        ({"command": "wake", "speed": 2.0}, "speed"),
        ({"command": 3}, "command"),
        ({}, "command"),
    ],
)
def test_a_bad_request_is_refused_by_its_field(fields, message):
    payload = msgpack.packb({"v": 1, "kind": "posture_request", **fields})
    with pytest.raises(MessageError, match=message):
        PostureRequest.decode(payload)


def test_a_request_built_in_code_is_checked_too():
    with pytest.raises(InputError, match=r"posture.speed: 0.0 is outside \(0, 1\]"):
        PostureRequest("wake", speed=0.0)


def test_a_request_carries_its_ticket_and_the_ticket_request_round_trips():
    from models.gate.tickets import sign_posture
    from models.wire.posture import (
        PostureTicketRequest,
        decode_posture_ticket,
        encode_posture_ticket,
    )

    ticket = sign_posture(b"k" * 32, "nao1", "nao", "posture", "Crouch", 0.25)
    r = PostureRequest("posture", "Crouch", 0.25, "ada", ticket)
    assert PostureRequest.decode(r.encode()) == r
    assert decode_posture_ticket(encode_posture_ticket(ticket)) == ticket
    asked = PostureTicketRequest("nao1", "nao", "rest", speed=0.2, operator="ada")
    assert PostureTicketRequest.decode(asked.encode()) == asked
    for bad, message in [
        ({"robot": ""}, "the robot must be named"),
        ({"target": "robot"}, "target 'robot'"),
        ({"command": "dance"}, "'dance' is not one of"),
    ]:
        fields = {"robot": "nao1", "target": "nao", "command": "wake", **bad}
        payload = msgpack.packb({"v": 1, "kind": "posture_ticket_request", **fields})
        with pytest.raises(MessageError, match=message):
            PostureTicketRequest.decode(payload)
