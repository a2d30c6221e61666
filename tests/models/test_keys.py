"""models.wire.keys: every Zenoh key of dualsim, with its builder, parser and wildcard.

The literal keys are those of docs/reference/zenoh-keys.md's key table, written out here by hand.
"""

from __future__ import annotations

import string

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.errors import InputError
from models.wire import keys
from models.wire.keys import ALL_KEYS

FAST = settings(max_examples=30, deadline=None, database=None)
CHUNK_CHARS = string.ascii_letters + string.digits + "_.-"
chunks = st.text(alphabet=CHUNK_CHARS, min_size=1, max_size=24)

# (format, fields given, the key docs/reference/zenoh-keys.md spells)
DESIGN_TABLE = [
    (keys.RUN_PROGRESS, {"run": "r42"}, "dualsim/run/r42/progress"),
    (keys.RUN_STATUS, {"run": "r42"}, "dualsim/run/r42/status"),
    (keys.RUN_CANDIDATE, {"run": "r42", "candidate": "c7"}, "dualsim/run/r42/candidates/c7"),
    (keys.RUN_GATE, {"run": "r42", "verb": "approve"}, "dualsim/run/r42/gate/approve"),
    (keys.RUN_TICKET, {"run": "r42"}, "dualsim/run/r42/ticket"),
    (
        keys.WORKER_TOKEN,
        {"role": "primary", "engine": "bullet", "worker": "w-1"},
        "dualsim/worker/primary/bullet/w-1",
    ),
    (
        keys.WORKER_EVAL,
        {"role": "validation", "engine": "mujoco", "worker": "host.2"},
        "dualsim/worker/validation/mujoco/host.2/eval",
    ),
    (keys.ROBOT_STATE, {"robot": "nao1"}, "dualsim/robot/nao1/state"),
    (keys.ROBOT_EXECUTE, {"robot": "nao1"}, "dualsim/robot/nao1/execute"),
    (
        keys.ROBOT_OUTCOME,
        {"robot": "nao1", "execution": "x_9"},
        "dualsim/robot/nao1/outcome/x_9",
    ),
    (
        keys.ROBOT_OUTCOME_ACK,
        {"robot": "nao1", "execution": "x_9"},
        "dualsim/robot/nao1/outcome-ack/x_9",
    ),
    (keys.ROBOT_ESTOP, {"robot": "nao1"}, "dualsim/robot/nao1/estop"),
    (keys.ROBOT_HEARTBEAT, {"robot": "nao1"}, "dualsim/robot/nao1/heartbeat"),
    (keys.ROBOT_POSTURE, {"robot": "nao1"}, "dualsim/robot/nao1/posture"),
    (keys.ROBOT_RESET, {"robot": "nao1"}, "dualsim/robot/nao1/reset"),
    (keys.ROBOT_TOKEN, {"robot": "mock"}, "dualsim/robot/mock"),
]
IDS = [fmt.pattern for fmt, _, _ in DESIGN_TABLE]


def test_all_keys_holds_every_format_of_the_design_table_once():
    assert len(ALL_KEYS) == len(DESIGN_TABLE) == 16
    assert {fmt.pattern for fmt, _, _ in DESIGN_TABLE} == {k.pattern for k in ALL_KEYS}
    assert len({k.pattern for k in ALL_KEYS}) == len(ALL_KEYS)


@pytest.mark.parametrize(("fmt", "values", "literal"), DESIGN_TABLE, ids=IDS)
def test_built_keys_equal_the_design_table(fmt, values, literal):
    assert fmt.build(**values) == literal
    assert fmt.parse(literal) == values
    assert set(fmt.fields) == set(values)


@pytest.mark.parametrize("fmt", ALL_KEYS, ids=lambda f: f.pattern)
@FAST
@given(data=st.data())
def test_build_then_parse_round_trips(fmt, data):
    values = {name: data.draw(chunks, label=name) for name in fmt.fields}
    key = fmt.build(**values)
    assert key.startswith("dualsim/")
    # One chunk per field: the key has as many '/' as the pattern.
    assert key.count("/") == fmt.pattern.count("/")
    for v in values.values():
        assert v in key
    assert fmt.parse(key) == values


@pytest.mark.parametrize("fmt", ALL_KEYS, ids=lambda f: f.pattern)
@FAST
@given(data=st.data())
def test_parse_refuses_keys_of_every_other_format(fmt, data):
    for other in ALL_KEYS:
        if other is fmt:
            continue
        values = {name: data.draw(chunks, label=f"{other.pattern}:{name}") for name in other.fields}
        with pytest.raises(InputError):
            fmt.parse(other.build(**values))


def test_a_worker_eval_key_is_not_a_worker_token_and_back():
    with pytest.raises(InputError, match="dualsim/worker"):
        keys.WORKER_TOKEN.parse("dualsim/worker/primary/bullet/w1/eval")
    with pytest.raises(InputError):
        keys.WORKER_EVAL.parse("dualsim/worker/primary/bullet/w1")
    with pytest.raises(InputError):
        keys.ROBOT_TOKEN.parse("dualsim/robot/nao/state")


@pytest.mark.parametrize(
    "key",
    [
        "",
        "dualsim/run//progress",  # empty chunk
        "dualsim/run/r1/progress/",
        "/dualsim/run/r1/progress",
        "dualsim/run/r1/progress/more",
        "xdualsim/run/r1/progress",
        "dualsim/run/r1/progressx",
        "dualsim/run/a/b/progress",  # two chunks for one field
        "dualsim/RUN/r1/progress",
    ],
)
def test_parse_refuses_malformed_keys(key):
    with pytest.raises(InputError):
        keys.RUN_PROGRESS.parse(key)


@pytest.mark.parametrize(
    "bad", ["a/b", "*", "**", "a*", "$x", "a$", "a?", "?", "#", "a#b", "", "a b", "é", "a\n"]
)
@pytest.mark.parametrize("fmt", ALL_KEYS, ids=lambda f: f.pattern)
def test_build_refuses_values_that_are_not_one_plain_chunk(fmt, bad):
    for name in fmt.fields:
        values = {f: "ok" for f in fmt.fields}
        values[name] = bad
        with pytest.raises(InputError, match=name):
            fmt.build(**values)


@pytest.mark.parametrize("value", [5, None, 1.5, b"bytes"])
def test_build_refuses_non_strings(value):
    with pytest.raises(InputError):
        keys.ROBOT_STATE.build(robot=value)


@pytest.mark.parametrize("fmt", ALL_KEYS, ids=lambda f: f.pattern)
def test_build_refuses_missing_and_extra_fields(fmt):
    full = {f: "v" for f in fmt.fields}
    for name in fmt.fields:
        partial = {f: v for f, v in full.items() if f != name}
        with pytest.raises(InputError):
            fmt.build(**partial)
    with pytest.raises(InputError):
        fmt.build(**full, extra="v")
    with pytest.raises(InputError):
        fmt.build()


@pytest.mark.parametrize("fmt", ALL_KEYS, ids=lambda f: f.pattern)
def test_wildcard_fills_every_unspecified_field_with_a_star(fmt):
    star = fmt.wildcard()
    assert "{" not in star
    assert star.split("/").count("*") == len(fmt.fields)
    with pytest.raises(InputError):  # a wildcard is a pattern, not a concrete key
        fmt.parse(star)


def test_wildcard_keeps_the_given_fields():
    assert keys.WORKER_EVAL.wildcard() == "dualsim/worker/*/*/*/eval"
    assert keys.WORKER_EVAL.wildcard(engine="bullet") == "dualsim/worker/*/bullet/*/eval"
    assert keys.WORKER_EVAL.wildcard(worker="w1") == "dualsim/worker/*/*/w1/eval"
    assert (
        keys.WORKER_TOKEN.wildcard(role="validation", engine="mujoco")
        == "dualsim/worker/validation/mujoco/*"
    )
    assert keys.RUN_CANDIDATE.wildcard(run="r1") == "dualsim/run/r1/candidates/*"
    assert keys.ROBOT_OUTCOME.wildcard(robot="nao") == "dualsim/robot/nao/outcome/*"
    assert keys.ROBOT_TOKEN.wildcard() == "dualsim/robot/*"
    assert keys.RUN_GATE.wildcard(run="r1", verb="list") == keys.RUN_GATE.build(
        run="r1", verb="list"
    )


def test_wildcard_refuses_unknown_fields_and_bad_chunks():
    with pytest.raises(InputError, match="robot"):
        keys.RUN_PROGRESS.wildcard(robot="nao")
    for bad in ["a/b", "", "a b"]:
        with pytest.raises(InputError):
            keys.RUN_PROGRESS.wildcard(run=bad)


def test_wildcard_refuses_a_non_string_with_input_error():
    """InputError is "the one exception type for bad input anywhere in the kernel"
    (models/errors.py), and build() refuses a non-string with it; wildcard() should too."""
    with pytest.raises(InputError):
        keys.RUN_PROGRESS.wildcard(run=5)
