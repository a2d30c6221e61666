"""The keys of the views the operator acts from (Gate and Robot): each runs the selected
candidate, or moves, wakes, rests or resets the target robot, and none does it here. The
view posts what was asked; the app checks it against what it knows, asks the operator
to confirm where a real NAO would move, and hands the request to :mod:`tui.operator`."""

from __future__ import annotations

from typing import ClassVar

from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.message import Message


class ActingView(Vertical):
    """A view with the keys that act on the target robot (the Gate view adds its own)."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("e", "execute", "Execute"),
        Binding("t", "target", "Target"),
        Binding("minus", "speed(-1)", "Slower"),
        Binding("plus,equals_sign", "speed(1)", "Faster"),
        Binding("u", "posture('stand')", "Stand up"),
        Binding("w", "posture('wake')", "Wake", show=False),
        Binding("r", "posture('rest')", "Rest", show=False),
        Binding("ctrl+r", "reset_estop", "Reset e-stop", show=False),
    ]

    class Execute(Message):
        """Run the selected candidate on the target robot at the chosen speed."""

    class Target(Message):
        """Target the next robot known."""

    class Speed(Message):
        """Step the chosen speed up (``step`` > 0) or down through those on offer."""

        def __init__(self, step: int) -> None:
            super().__init__()
            self.step = step

    class Posture(Message):
        """A posture command for the target robot: ``stand``, ``wake`` or ``rest``."""

        def __init__(self, key: str) -> None:
            super().__init__()
            self.key = key

    class ResetEstop(Message):
        """Release the target robot's latched e-stop."""

    def action_execute(self) -> None:
        self.post_message(self.Execute())

    def action_target(self) -> None:
        self.post_message(self.Target())

    def action_speed(self, step: int) -> None:
        self.post_message(self.Speed(step))

    def action_posture(self, key: str) -> None:
        self.post_message(self.Posture(key))

    def action_reset_estop(self) -> None:
        self.post_message(self.ResetEstop())
