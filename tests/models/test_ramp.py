"""The speed ramp per robot, as a pure rule: what opens, what closes, what is refused."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from models.gate.ramp import position, refusal

RAMP = (0.25, 0.5, 1.0)


def test_a_fresh_robot_gets_the_first_validated_step_only():
    pos = position(RAMP, (0.25, 0.5, 1.0), [])
    assert pos.cap == 0.25 and pos.allows(0.25) and not pos.allows(0.5)
    pos = position(RAMP, (0.5, 1.0), [])  # 0.25 was not validated: the ramp starts at 0.5
    assert pos.steps == (0.5, 1.0) and pos.cap == 0.5


def test_a_transfer_opens_the_next_step_and_a_fall_closes_one():
    validated = (0.25, 0.5, 1.0)
    assert position(RAMP, validated, [(0.25, "transferred")]).cap == 0.5
    assert position(RAMP, validated, [(0.25, "transferred"), (0.5, "transferred")]).cap == 1.0
    back = position(RAMP, validated, [(0.25, "transferred"), (0.5, "fell")])
    assert back.cap == 0.25 and back.why == "fell at 0.5"
    # A fall below the open step sends it below that one.
    down = [(0.25, "transferred"), (0.5, "transferred"), (0.25, "fell")]
    assert position(RAMP, validated, down).cap == 0.25
    # Aborted and no-kick outcomes change nothing; a transfer at a lower step opens nothing.
    held = [(0.25, "transferred"), (0.5, "aborted"), (0.25, "transferred")]
    assert position(RAMP, validated, held).cap == 0.5


def test_refusals_name_the_robot_and_the_step_to_run_first():
    pos = position(RAMP, (0.25, 0.5), [])
    assert refusal(pos, 0.25, "nao-1") is None
    why = refusal(pos, 0.5, "nao-1")
    assert "not yet open on nao-1's ramp" in why and "run it at 0.25 first" in why
    assert "name the robot" in refusal(pos, 0.5, "")
    assert refusal(position(RAMP, (1.0,), []), 1.0, "") is None  # its first step
    assert "no speed of the ramp" in refusal(position((0.25,), (1.0,), []), 1.0, "nao-1")
    assert position((), (0.25, 1.0), []) is None and refusal(None, 1.0, "") is None


outcomes = st.lists(
    st.tuples(st.sampled_from(RAMP), st.sampled_from(("transferred", "fell", "aborted"))),
    max_size=12,
)


@given(outcomes)
def test_a_step_opens_only_on_a_transfer_at_the_step_below_it(history):
    """Replaying any robot's history outcome by outcome: the ramp opens at most one step
    at a time, and only when the open step transferred; anything else opens nothing."""
    for n, (speed, state) in enumerate(history):
        before = position(RAMP, RAMP, history[:n])
        after = position(RAMP, RAMP, history[: n + 1])
        if after.cap > before.cap:
            assert state == "transferred" and speed == before.cap
            assert after.cap == before.next_step()


def test_the_ramp_reads_every_speed_and_a_transfer_at_the_top_passes_it():
    pos = position(RAMP, (0.25,), [(0.25, "transferred")])
    assert pos.text() == "0.25 passed · 0.5 not validated · 1 not validated (transferred at 0.25)"
    assert pos.cap == 0.25 and pos.next_step() is None
    top = [(0.25, "transferred"), (0.5, "transferred"), (1.0, "transferred")]
    assert (
        position(RAMP, RAMP, top).text() == "0.25 passed · 0.5 passed · 1 passed (transferred at 1)"
    )
    fell = position(RAMP, RAMP, [*top, (1.0, "fell")])
    assert fell.cap == 0.5 and fell.text() == "0.25 passed · 0.5 open · 1 closed (fell at 1)"
