"""Auto mode's steps (tui.auto), on their own: the next play only once the last is
counted, and an end at once on the stop rule, a fall or an abort."""

from __future__ import annotations

import time

from models.wire.robot_protocol import Outcome
from models.wire.suggestion import SuggestReply
from models.wire.tracking import Summary
from tui.auto import Auto, Step


def reply(plays: int, candidate: str = "c1", stop: bool = False, robot: str = "r1"):
    why = "the best measured is close" if stop else "the highest upper confidence bound"
    return SuggestReply(robot, 0.25, 3, plays, stop, why, candidate)


def outcome(state: str, robot: str = "r1", final: bool = True) -> Outcome:
    return Outcome(
        "e1", robot, "c1", "ab" * 32, "mock", 0.25, state if final else "running", 1.0,
        "the robot fell" if state == "fell" else "", time.time(), Summary(),
    )  # fmt: skip


def test_it_plays_then_waits_until_the_play_is_counted():
    auto = Auto("r1")
    first = reply(0)
    assert auto.on_suggestion(first) == Step("play", "c1")
    auto.sent(first)
    assert auto.on_suggestion(reply(0, "c2")).action == "wait"  # asked again, not counted yet
    assert auto.on_outcome(outcome("transferred")).action == "wait"
    assert auto.on_suggestion(reply(1, "c2")) == Step("play", "c2")


def test_it_stops_on_the_stop_rule_a_fall_or_an_abort_and_hears_only_its_robot():
    assert Auto("r1").on_suggestion(reply(3, stop=True)).why.startswith("the stop rule: ")
    assert Auto("r1").on_suggestion(reply(0, robot="r2")).action == "wait"
    fell = Auto("r1").on_outcome(outcome("fell"))
    assert fell.action == "stop" and fell.why == "execution e1 fell: the robot fell"
    assert Auto("r1").on_outcome(outcome("aborted")).action == "stop"
    assert Auto("r1").on_outcome(outcome("fell", robot="r2")).action == "wait"
    assert Auto("r1").on_outcome(outcome("fell", final=False)).action == "wait"
