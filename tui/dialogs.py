"""The console's questions: confirm a run on the real NAO (or an e-stop's reset), and why
a candidate is rejected. Neither takes free text, so the e-stop key (space) stays the e-stop."""

from __future__ import annotations

from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import OptionList, Static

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
