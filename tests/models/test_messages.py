"""models.wire.codec and models.wire.evaluation: the MessagePack payloads of the evaluation protocol.

Round trips compare the decoded message with the one encoded. Every bad payload must
give a MessageError (an InputError) whose message names the field: "Decoding never
raises anything but MessageError" (models/wire.py), so a role can reply with one error
and keep serving. Bad payloads are built by editing a valid message's map by hand.
"""

from __future__ import annotations

import contextlib
import math

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.motion.keyframes import sample_kick
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.task.settings import SimSettings, default_settings
from models.wire.codec import MAX_PAYLOAD, SCHEMA_VERSION, Fields, MessageError, pack, unpack
from models.wire.evaluation import (
    MAX_BATCH,
    EvalItem,
    EvalReply,
    EvalRequest,
    decode_error,
    encode_error,
)
from models.wire.telemetry import Progress, Status

FAST = settings(max_examples=60, deadline=None, database=None)
HEX = "0123456789abcdef"
GENOME_A = "0" * 104
GENOME_B = "".join(HEX[i % 16] for i in range(104))


def episode(fitness: float = 812.5, engine: str = "bullet") -> Episode:
    return Episode(engine, fitness, 4.25, True, "contact:Torso", 0.5, -0.125, 47.5, 425, 0.75)


def request(items=None, engine: str = "bullet") -> EvalRequest:
    if items is None:
        items = (EvalItem(0, genome=GENOME_A), EvalItem(7, genome=GENOME_B))
    return EvalRequest(
        batch="run1-g3-b2",
        engine=engine,
        settings=default_settings(engine),
        scenario=Scenario(friction=0.8, ball_offset=(0.01, -0.02), latency=0.02, seed=4),
        items=tuple(items),
    )


def progress(g: int = 3) -> Progress:
    return Progress(
        run="run1",
        generation=g,
        generations=500,
        best=1875.5,
        mean=640.25,
        worst=12.0,
        best_genome=GENOME_B,
        evaluations=120,
        cached=7,
        evals_per_s=8.5,
        workers=2,
        eta_s=3600.0,
        time=1_700_000_000.25,
        extra={"restriction_mean": 3.5, "note": "ok"},
    )


def as_map(payload: bytes) -> dict:
    return msgpack.unpackb(payload, raw=False)


def repack(data) -> bytes:
    return msgpack.packb(data, use_bin_type=True)


def refused(decode, data, *words: str) -> MessageError:
    """decode(repack(data)) raises MessageError naming every one of ``words``."""
    payload = data if isinstance(data, bytes | None) else repack(data)
    with pytest.raises(MessageError) as info:
        decode(payload)
    for w in words:
        assert w in str(info.value), (w, str(info.value))
    return info.value


def test_message_error_is_an_input_error():
    assert issubclass(MessageError, InputError)


# --- round trips -----------------------------------------------------------------------------


def test_eval_request_with_genome_items_round_trips():
    req = request()
    payload = req.encode()
    assert isinstance(payload, bytes)
    data = as_map(payload)
    assert data["v"] == SCHEMA_VERSION == 1
    assert data["kind"] == "eval"
    assert data["items"] == [{"id": 0, "genome": GENOME_A}, {"id": 7, "genome": GENOME_B}]
    back = EvalRequest.decode(payload)
    assert back == req
    assert back.settings == default_settings("bullet")
    assert back.scenario.ball_offset == (0.01, -0.02)


def test_eval_request_with_a_motion_item_round_trips():
    kick = sample_kick()
    req = request(items=(EvalItem(1, motion=kick), EvalItem(2, genome=GENOME_B)), engine="mujoco")
    back = EvalRequest.decode(req.encode())
    assert back == req
    assert back.items[0].motion == kick
    assert back.items[0].genome is None
    assert back.items[0].resolve().content_hash() == kick.content_hash()
    assert back.settings.engine == "mujoco"


def test_eval_request_with_no_items_round_trips():
    req = request(items=())
    assert EvalRequest.decode(req.encode()) == req


def test_eval_reply_round_trips():
    reply = EvalReply("run1-g3-b2", "host-1.bullet.0", ((0, episode()), (7, episode(500.0))))
    data = as_map(reply.encode())
    assert data["kind"] == "episodes"
    assert data["episodes"][1] == {"id": 7, "episode": episode(500.0).to_dict()}
    back = EvalReply.decode(reply.encode())
    assert back == reply
    assert isinstance(back.episodes[0][1], Episode)


def test_progress_round_trips_and_extra_defaults_to_empty():
    p = progress()
    assert Progress.decode(p.encode()) == p
    data = as_map(p.encode())
    assert data["kind"] == "progress"
    del data["extra"]
    assert Progress.decode(repack(data)).extra == {}


def test_status_round_trips():
    status = Status(
        run="run1",
        state="running",
        config={"seed": 0, "population": 120, "ga": {"mutation_rate": 0.01}},
        settings=default_settings("bullet").to_dict(),
        history=(progress(0), progress(1)),
        workers=({"id": "w1", "engine": "bullet", "evals": 240},),
    )
    back = Status.decode(status.encode())
    assert back == status
    assert isinstance(back.history[1], Progress)
    assert back.history[1].generation == 1


def test_error_reply_round_trips():
    assert decode_error(encode_error("genome hex must be 104 digits")) == (
        "genome hex must be 104 digits"
    )
    assert as_map(encode_error("x")) == {"v": 1, "kind": "error", "error": "x"}


# --- refusals: the envelope ------------------------------------------------------------------


DECODERS = [EvalRequest.decode, EvalReply.decode, Progress.decode, Status.decode]
DECODER_IDS = ["eval", "episodes", "progress", "status"]


@pytest.mark.parametrize("decode", DECODERS, ids=DECODER_IDS)
@pytest.mark.parametrize(
    "payload", [b"", b"\xc1", b"\x92\x01", b"\xde\xad\xbe\xef" * 3, b"not msgpack at all"]
)
def test_garbage_bytes_are_refused(decode, payload):
    with pytest.raises(MessageError):
        decode(payload)


@pytest.mark.parametrize("decode", DECODERS, ids=DECODER_IDS)
@FAST
@given(st.binary(max_size=200))
def test_any_bytes_give_a_message_error_or_nothing_else(decode, payload):
    with contextlib.suppress(MessageError):
        decode(payload)


@pytest.mark.parametrize(("decode", "kind"), list(zip(DECODERS, DECODER_IDS, strict=True)))
def test_none_is_refused(decode, kind):
    refused(decode, None, kind, "empty")


def test_a_msgpack_list_is_refused():
    refused(EvalRequest.decode, repack([1, 2, 3]), "map", "list")


def test_a_wrong_schema_version_is_refused():
    data = as_map(request().encode())
    data["v"] = 2
    refused(EvalRequest.decode, data, "schema version", "2")
    del data["v"]
    refused(EvalRequest.decode, data, "schema version")


def test_a_wrong_kind_is_refused():
    payload = EvalReply("b", "w", ()).encode()
    refused(EvalRequest.decode, payload, "'eval'", "'episodes'")
    refused(Progress.decode, request().encode(), "'progress'", "'eval'")
    data = as_map(request().encode())
    del data["kind"]
    refused(EvalRequest.decode, data, "'eval'")


def test_a_payload_over_max_payload_is_refused():
    big = b"\x00" * (MAX_PAYLOAD + 1)
    err = refused(EvalRequest.decode, big, str(MAX_PAYLOAD))
    assert "bytes" in str(err)


def test_a_payload_of_exactly_max_payload_is_read():
    # A valid map padded with a string field to exactly MAX_PAYLOAD bytes.
    head = repack({"v": 1, "kind": "error", "error": ""})
    pad = MAX_PAYLOAD - len(head) - 4  # str32 header grows from 1 to 5 bytes
    payload = repack({"v": 1, "kind": "error", "error": "x" * pad})
    assert len(payload) == MAX_PAYLOAD
    f = unpack(payload, "error")
    assert len(f.data["error"]) == pad


# --- refusals: eval fields -------------------------------------------------------------------


@pytest.mark.parametrize("name", ["batch", "engine", "settings", "scenario", "items"])
def test_a_missing_eval_field_is_refused_by_name(name):
    data = as_map(request().encode())
    del data[name]
    refused(EvalRequest.decode, data, repr(name))


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("batch", 17),
        ("batch", None),
        ("batch", "b" * 201),
        ("engine", 3),
        ("settings", [1, 2]),
        ("settings", "bullet"),
        ("scenario", 1.5),
        ("items", {"id": 0}),
        ("items", [1, 2]),
        ("items", "x"),
    ],
)
def test_a_wrong_typed_eval_field_is_refused_by_name(name, value):
    data = as_map(request().encode())
    data[name] = value
    refused(EvalRequest.decode, data, repr(name))


def test_an_unknown_engine_is_refused():
    data = as_map(request().encode())
    data["engine"] = "ode"
    refused(EvalRequest.decode, data, "engine", "'ode'")


def test_settings_of_another_engine_are_refused():
    data = as_map(request().encode())
    data["engine"] = "mujoco"  # settings stay bullet's
    refused(EvalRequest.decode, data, "'bullet'", "'mujoco'")


def test_bad_settings_and_scenario_are_refused_by_key():
    data = as_map(request().encode())
    data["settings"]["frobnicate"] = 1
    refused(EvalRequest.decode, data, "frobnicate")
    data = as_map(request().encode())
    data["settings"]["servo"]["stiffness_scale"] = "stiff"
    refused(EvalRequest.decode, data, "stiffness_scale")
    data = as_map(request().encode())
    data["settings"]["servo"]["kp"] = 60.0  # no engine-specific gains: the servo is physical
    refused(EvalRequest.decode, data, "kp")
    data = as_map(request().encode())
    data["scenario"]["gravity"] = 9.81
    refused(EvalRequest.decode, data, "gravity")
    data = as_map(request().encode())
    data["scenario"]["friction"] = 99.0
    refused(EvalRequest.decode, data, "friction")


@pytest.mark.parametrize("timestep", [0, 0.0, float("nan")])
def test_a_zero_or_nan_timestep_in_settings_is_a_message_error(timestep):
    data = as_map(request().encode())
    data["settings"]["timestep"] = timestep
    refused(EvalRequest.decode, data, "timestep")


@pytest.mark.parametrize(
    "genome",
    ["z" * 104, "0" * 103, "0" * 105, "", "0" * 100 + "g000", 42, None],
)
def test_a_bad_genome_is_refused(genome):
    data = as_map(request().encode())
    data["items"][1]["genome"] = genome
    err = refused(EvalRequest.decode, data, "genome")
    assert str(err).startswith("eval")


def test_duplicate_item_ids_are_refused():
    req = request(items=(EvalItem(3, genome=GENOME_A), EvalItem(3, genome=GENOME_B)))
    refused(EvalRequest.decode, req.encode(), "unique")


def test_an_item_with_both_genome_and_motion_or_neither_is_refused():
    data = as_map(request().encode())
    data["items"][0]["motion"] = sample_kick().to_dict()
    refused(EvalRequest.decode, data, "items[0]", "'genome'", "'motion'")
    data = as_map(request().encode())
    del data["items"][1]["genome"]
    refused(EvalRequest.decode, data, "items[1]", "'genome'", "'motion'")


@pytest.mark.parametrize("ident", [-1, "3", 1.0, True, None])
def test_a_bad_item_id_is_refused(ident):
    data = as_map(request().encode())
    data["items"][0]["id"] = ident
    refused(EvalRequest.decode, data, "items[0]", "'id'")


def test_a_bad_motion_item_is_refused_naming_the_joint():
    data = as_map(request(items=(EvalItem(0, motion=sample_kick()),)).encode())
    data["items"][0]["motion"]["keyframes"][2][5] = 99.0  # far past any limit
    joint = data["items"][0]["motion"]["joints"][5]
    refused(EvalRequest.decode, data, "keyframe 3", joint)
    data = as_map(request(items=(EvalItem(0, motion=sample_kick()),)).encode())
    data["items"][0]["motion"] = "kick.json"
    refused(EvalRequest.decode, data, "'motion'")


def test_more_than_max_batch_items_are_refused():
    items = [{"id": i, "genome": GENOME_A} for i in range(MAX_BATCH + 1)]
    data = as_map(request().encode())
    data["items"] = items
    refused(EvalRequest.decode, data, "'items'", str(MAX_BATCH))
    data["items"] = items[:MAX_BATCH]
    assert len(EvalRequest.decode(repack(data)).items) == MAX_BATCH


msgpack_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**64 - 1)
    | st.floats()
    | st.text(max_size=8)
    | st.binary(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


@FAST
@given(
    st.sampled_from(["batch", "engine", "settings", "scenario", "items", "v", "kind", "extra"]),
    msgpack_values,
)
def test_any_value_in_any_eval_field_gives_a_message_error_or_a_request(name, value):
    data = as_map(request(items=(EvalItem(0, motion=sample_kick()),)).encode())
    data[name] = value
    with contextlib.suppress(MessageError):
        EvalRequest.decode(repack(data))


@FAST
@given(
    st.sampled_from(["friction", "mass_scale", "mass_jitter", "ball_offset", "latency", "seed"]),
    msgpack_values,
)
def test_any_value_in_any_scenario_field_gives_a_message_error_or_a_request(name, value):
    data = as_map(request().encode())
    data["scenario"][name] = value
    with contextlib.suppress(MessageError):
        EvalRequest.decode(repack(data))


@FAST
@given(st.sampled_from(["id", "genome", "motion"]), msgpack_values)
def test_any_value_in_an_item_field_gives_a_message_error_or_a_request(name, value):
    data = as_map(request().encode())
    data["items"][0][name] = value
    with contextlib.suppress(MessageError):
        EvalRequest.decode(repack(data))


# --- refusals: episodes, progress, status ----------------------------------------------------


def test_a_bad_episodes_reply_is_refused_by_name():
    good = as_map(EvalReply("b", "w", ((0, episode()),)).encode())
    for name in ("batch", "worker", "episodes"):
        data = as_map(repack(good))
        del data[name]
        refused(EvalReply.decode, data, repr(name))
    data = as_map(repack(good))
    del data["episodes"][0]["episode"]["fitness"]
    refused(EvalReply.decode, data, "episodes[0]", "fitness")
    data = as_map(repack(good))
    data["episodes"][0]["episode"]["colour"] = "red"
    refused(EvalReply.decode, data, "episodes[0]", "colour")
    data = as_map(repack(good))
    data["episodes"][0]["id"] = -5
    refused(EvalReply.decode, data, "'id'")
    data = as_map(repack(good))
    data["episodes"][0]["episode"] = [1, 2]
    refused(EvalReply.decode, data, "'episode'")


@pytest.mark.parametrize(
    ("name", "value"),
    [("fitness", "high"), ("upright_time", None), ("fell", "no"), ("steps", 4.5)],
)
def test_a_wrong_typed_episode_field_is_refused(name, value):
    """A worker's reply with a wrong-typed episode field is bad input: decoding must refuse
    it, or the evolver meets a string fitness later, far from the message."""
    data = as_map(EvalReply("b", "w", ((0, episode()),)).encode())
    data["episodes"][0]["episode"][name] = value
    refused(EvalReply.decode, data, name)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("generation", "3"),
        ("generation", -1),
        ("best", "high"),
        ("best", float("nan")),
        ("mean", float("inf")),
        ("evals_per_s", -1.0),
        ("workers", True),
        ("run", 5),
        ("extra", [1]),
    ],
)
def test_a_bad_progress_field_is_refused_by_name(name, value):
    data = as_map(progress().encode())
    data[name] = value
    refused(Progress.decode, data, repr(name))


def test_a_bad_status_is_refused_by_name():
    good = Status("r", "running", {}, {}, (progress(),), ()).encode()
    data = as_map(good)
    data["history"][0]["best"] = "x"
    refused(Status.decode, data, "history[0]", "'best'")
    data = as_map(good)
    data["workers"] = ["w1"]
    refused(Status.decode, data, "'workers'")
    data = as_map(good)
    del data["state"]
    refused(Status.decode, data, "'state'")


# --- Fields ----------------------------------------------------------------------------------


def test_fields_int_range_and_type():
    f = Fields({"n": 5, "b": True, "x": 2.0, "s": "5"}, "msg")
    assert f.int("n") == 5
    assert f.int("n", 5, 5) == 5  # bounds are inclusive
    assert f.int("n", lo=0) == 5
    for lo, hi in [(6, None), (None, 4), (0, 4), (6, 10)]:
        with pytest.raises(MessageError, match=r"msg: field 'n' = 5 is outside"):
            f.int("n", lo, hi)
    for name in ("b", "x", "s"):
        with pytest.raises(MessageError, match=f"'{name}' must be an integer"):
            f.int(name)
    with pytest.raises(MessageError, match="msg: missing field 'zz'"):
        f.int("zz")


def test_fields_float_range_and_type():
    f = Fields({"x": 1.5, "i": 2, "nan": math.nan, "inf": -math.inf, "b": False, "s": "1"}, "m")
    assert f.float("x", 0.0, 1.5) == 1.5
    got = f.float("i", 0, 3)
    assert got == 2.0 and isinstance(got, float)
    with pytest.raises(MessageError, match=r"'x' = 1.5 is outside"):
        f.float("x", 0.0, 1.0)
    with pytest.raises(MessageError, match=r"'x' = 1.5 is outside"):
        f.float("x", lo=2.0)
    for name in ("nan", "inf", "b", "s"):
        with pytest.raises(MessageError, match=f"'{name}' must be a finite number"):
            f.float(name)


def test_fields_str_bool_map_list_maps():
    f = Fields({"s": "abc", "t": True, "m": {"k": 1}, "l": [1, 2, 3], "ms": [{"a": 1}, 2]}, "w")
    assert f.str("s", 3) == "abc"
    with pytest.raises(MessageError, match="'s' must be a string of at most 2"):
        f.str("s", 2)
    with pytest.raises(MessageError, match="'t'"):
        f.str("t")
    assert f.bool("t") is True
    with pytest.raises(MessageError, match="'s' must be true or false"):
        f.bool("s")
    sub = f.map("m")
    assert sub.int("k") == 1
    with pytest.raises(MessageError, match=r"w\.m: missing field 'q'"):
        sub.int("q")
    with pytest.raises(MessageError, match="'l' must be a map"):
        f.map("l")
    assert f.list("l", 3) == [1, 2, 3]
    with pytest.raises(MessageError, match="'l' must be a list of at most 2"):
        f.list("l", 2)
    with pytest.raises(MessageError, match="'ms' must be a list of maps"):
        f.maps("ms")
    assert f.optional("s") and not f.optional("nope")


def test_pack_then_unpack_gives_the_body():
    payload = pack("thing", {"a": 1, "b": [1.5, "x"]})
    f = unpack(payload, "thing")
    assert f.data == {"v": 1, "kind": "thing", "a": 1, "b": [1.5, "x"]}
    with pytest.raises(MessageError):
        unpack(payload, "other")


# --- error replies ---------------------------------------------------------------------------


@FAST
@given(st.text(max_size=200))
def test_encode_error_decode_error_round_trip(message):
    assert decode_error(encode_error(message)) == message


@FAST
@given(st.one_of(st.none(), st.binary(max_size=100), msgpack_values.map(repack)))
def test_decode_error_never_raises(payload):
    out = decode_error(payload)
    assert isinstance(out, str)


def test_decode_error_of_garbage_says_so():
    assert "undecodable" in decode_error(b"\xc1")
    assert "undecodable" in decode_error(None)
    assert "undecodable" in decode_error(request().encode())
    assert "undecodable" in decode_error(repack({"v": 1, "kind": "error", "error": 5}))


# --- SimSettings.from_dict -------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["bullet", "mujoco"])
def test_sim_settings_from_dict_round_trips_the_defaults(engine):
    s = default_settings(engine)
    assert SimSettings.from_dict(s.to_dict()) == s
    # Also through MessagePack, as it travels.
    assert SimSettings.from_dict(as_map(repack(s.to_dict()))) == s
    assert SimSettings.from_dict(s.to_dict()).settings_id() == s.settings_id()


@pytest.mark.parametrize(
    ("path", "name"),
    [((), "warp_factor"), (("servo",), "stiffness"), (("contacts",), "ice")],
)
def test_sim_settings_from_dict_refuses_unknown_keys_by_name(path, name):
    d = default_settings("bullet").to_dict()
    target = d
    for p in path:
        target = target[p]
    target[name] = 1.0
    with pytest.raises(InputError, match=name):
        SimSettings.from_dict(d)


def test_sim_settings_from_dict_refuses_a_missing_key_and_a_non_map():
    d = default_settings("mujoco").to_dict()
    del d["timestep"]
    with pytest.raises(InputError, match="timestep"):
        SimSettings.from_dict(d)
    with pytest.raises(InputError):
        SimSettings.from_dict([1, 2])
