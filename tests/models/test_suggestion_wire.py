"""The suggest query and its answer on the wire (models.wire.suggestion)."""

from __future__ import annotations

import msgpack
import pytest

from models.adaptation.pool import Kick, Play
from models.adaptation.suggest import BUDGET, suggest
from models.wire.codec import MessageError
from models.wire.suggestion import Measurement, SuggestReply, SuggestRequest

KICKS = [Kick("a", (0.0, 5.0, 0.05), 0.6), Kick("b", (20.0, 10.0, 0.02), 0.4)]


def test_a_request_round_trips_and_defaults_to_the_first_step_and_the_budget():
    r = SuggestRequest("nao1", 0.5, 4)
    assert SuggestRequest.decode(r.encode()) == r
    bare = msgpack.packb({"v": 1, "kind": "suggest_request", "robot": "nao1"})
    assert SuggestRequest.decode(bare) == SuggestRequest("nao1", 0.0, BUDGET)


@pytest.mark.parametrize(
    ("change", "said"),
    [({"robot": ""}, "name a robot"), ({"speed": 2.0}, "speed"), ({"budget": 0}, "budget")],
)
def test_a_bad_request_says_which_field(change, said):
    data = msgpack.unpackb(SuggestRequest("nao1").encode()) | change
    with pytest.raises(MessageError, match=said):
        SuggestRequest.decode(msgpack.packb(data))


def test_a_go_and_a_stop_round_trip_and_read_as_one_line():
    go = SuggestReply.of("nao1", 0.25, 2, suggest(KICKS, []))
    assert SuggestReply.decode(go.encode()) == go and not go.stop
    assert go.text().startswith("nao1 at speed 0.25: 0 plays, pool of 2: play a: predicted")
    stop = SuggestReply.of("nao1", 0.25, 2, suggest(KICKS, [Play("a", 0.9, False)]))
    assert SuggestReply.decode(stop.encode()) == stop and stop.stop
    assert stop.candidate == "a" and stop.text().endswith("; keep a")
    assert stop.text().startswith("nao1 at speed 0.25: 1 play, pool of 2")
    none = SuggestReply.of("nao1", 0.25, 2, suggest(KICKS, [Play("a", 0, True)], budget=1))
    assert none.stop and none.candidate == "" and SuggestReply.decode(none.encode()) == none


def test_a_measurement_round_trips_and_refuses_a_ball_past_any_pitch():
    m = Measurement("nao1", "e1", 0.75, "ann")
    assert Measurement.decode(m.encode()) == m
    for bad in (float("nan"), 1e3, "far"):
        data = msgpack.unpackb(m.encode()) | {"ball_m": bad}
        with pytest.raises(MessageError, match="ball_m"):
            Measurement.decode(msgpack.packb(data))
