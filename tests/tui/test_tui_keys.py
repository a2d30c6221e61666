"""Keys pressed faster than the console switches views: the last one pressed wins."""

from __future__ import annotations

import pytest

from tui.cli import make_app
from tui.options import ConsoleOptions

pytestmark = pytest.mark.asyncio


async def test_a_view_key_pressed_before_the_last_switch_settled_wins() -> None:
    app = make_app(ConsoleOptions(live=False, clock=lambda: 0.0, operator="tester"))
    async with app.run_test(size=(120, 36)) as pilot:
        for then in ("robot", "log", "run"):
            app.action_view("log" if then == "run" else "run")
            await pilot.pause()
            # Both switches before the Gate view's TabActivated message is handled.
            app.action_view("gate")
            app.action_view(then)
            await pilot.pause()
            await pilot.pause()
            assert app.tabs.active == then, f"gate, {then}: on {app.tabs.active}"


async def test_a_late_focus_in_a_hidden_view_neither_brings_it_back_nor_takes_keys() -> None:
    app = make_app(ConsoleOptions(live=False, clock=lambda: 0.0, operator="tester"))
    async with app.run_test(size=(120, 36)) as pilot:
        await pilot.press("2", "3")
        app.gate_view.table.focus()  # as the Gate view's switch does, a few messages late
        await pilot.pause()
        await pilot.pause()
        assert app.tabs.active == "robot"
        assert app.focused is app.robot_view  # the view shown keeps the focus, and its keys
