"""The console's questions: confirm a run on the real NAO (or an e-stop's reset), why a
candidate is rejected, and how far the ball went on a robot that measures none. None
takes free text (the last a number), and the e-stop key (space) is the app's priority
binding, so it stays the e-stop over every one."""

from __future__ import annotations

from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Input, OptionList, Static

REJECT_REASONS = (
    "falls or nearly falls when watched",
    "hits its own foot or the other leg",
    "too violent for the hardware",
    "does not kick the ball",
    "rejected by the operator",
)


class ConfirmNao(ModalScreen[bool]):
    """``y`` says yes (runs the motion on the real robot, or what ``yes`` names); anything
    else in the bindings cancels."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("y", "answer(True)", "Yes, run it"),
        Binding("n,escape", "answer(False)", "No"),
    ]

    def __init__(self, question: str, yes: str = "run it on the robot") -> None:
        super().__init__()
        self._question, self._yes = question, yes

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Static(self._question, id="dialog-question")
            yield Static(f"[b]y[/] {self._yes} · [b]n[/] cancel · [b]space[/] E-STOP")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)


class RejectReason(ModalScreen[str]):
    """Pick a reason (enter) or cancel (escape); the reason goes to the gate's record."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

    def __init__(self, candidate: str) -> None:
        super().__init__()
        self._candidate = candidate

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Static(f"Reject [b]{self._candidate}[/]: why?", id="dialog-question")
            yield OptionList(*REJECT_REASONS, id="reasons")
            yield Static("[b]enter[/] reject · [b]escape[/] cancel · [b]space[/] E-STOP")

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(REJECT_REASONS[event.option_index])

    def action_cancel(self) -> None:
        self.dismiss("")


class BallTravel(ModalScreen[float | None]):
    """How far the ball went forward (m), typed after a play on a robot that measures
    none (a NAO): enter records it, escape skips (the play then teaches its adaptation
    nothing)."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "skip", "Skip")]

    def __init__(self, robot: str, execution: str, candidate: str) -> None:
        super().__init__()
        self._what = f"[b]{candidate}[/] on [b]{robot}[/] (execution {execution})"

    def compose(self) -> ComposeResult:
        with Vertical(id="dialog"):
            yield Static(
                f"How far did the ball go forward after {self._what}? In metres, "
                "measured from its spot (0 if it did not move).",
                id="dialog-question",
            )
            yield Input(placeholder="e.g. 0.8", type="number", id="ball")
            yield Static("[b]enter[/] record · [b]escape[/] skip · [b]space[/] E-STOP")

    def on_input_submitted(self, event: Input.Submitted) -> None:
        try:
            self.dismiss(float(event.value))
        except ValueError:
            self.notify(f"{event.value!r} is not a number of metres", severity="warning")

    def action_skip(self) -> None:
        self.dismiss(None)
