"""The Gate view: every candidate with its state, primary fitness, validation trials,
verdict and reality outcome, and the highlighted one's trials and executions."""

from __future__ import annotations

import time
from typing import Any, ClassVar, Self

from rich.markup import escape
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.message import Message
from textual.widgets import DataTable, Static

from models.gate.lifecycle import PENDING
from models.gate.selection import Selection, counts
from models.wire.candidates import CandidateView
from tui import fmt
from tui.model import Candidates
from tui.views import put
from tui.views.acting import ActingView

TRIAL_HEADER = (
    "stage speed trial engine    friction mass  latency  fitness upright  ball dx  tilt  result"
)
COLUMNS = ("candidate", "gen", "state", "fitness", "trials", "verdict", "speeds", "outcome")


class GateView(ActingView, inherit_bindings=False):
    """The candidates, and the keys that decide on the highlighted one; its execute, speed
    and robot keys are the Robot view's too (:class:`ActingView`)."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("a", "verdict('approve')", "Approve"),
        Binding("x", "verdict('reject')", "Reject"),
        Binding("v", "verdict('revalidate')", "Revalidate"),
        Binding("f", "playable", "Playable only"),
        *ActingView.BINDINGS,
    ]

    class Highlighted(Message):
        """The operator moved to another candidate."""

        def __init__(self, candidate: str) -> None:
            super().__init__()
            self.candidate = candidate

    class Verdict(Message):
        """The operator's word on ``candidate`` ("" none selected): ``verb`` is
        ``approve`` (for the target robot), ``reject`` or ``revalidate``."""

        def __init__(self, verb: str, candidate: str) -> None:
            super().__init__()
            self.verb, self.candidate = verb, candidate

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        # Held, not queried: updates may arrive while the app tears the screen down.
        self.table: DataTable = DataTable(id="candidates", cursor_type="row", zebra_stripes=True)
        for name in COLUMNS:
            self.table.add_column(name, key=name)
        #: Only the candidates an operator may run (f), among hundreds of elites.
        self.playable = False
        self.counts = Static("", id="gate-counts")
        self.detail = Static(
            "No candidates yet: a generation's best becomes one once it reaches the "
            "gate threshold.",
            id="candidate-detail",
        )

    def compose(self) -> ComposeResult:
        yield self.counts
        yield self.table
        yield self.detail

    def focus(self, scroll_visible: bool = True) -> Self:
        """The table takes the view's focus: its cursor keys pick the candidate."""
        self.table.focus(scroll_visible)
        return self

    def action_playable(self) -> None:
        self.playable = not self.playable
        self.post_message(self.Highlighted(self.selected))  # the app renders the view again

    def action_verdict(self, verb: str) -> None:
        self.post_message(self.Verdict(verb, self.selected))

    @property
    def selected(self) -> str:
        table = self.table
        if not table.row_count:
            return ""
        return str(table.coordinate_to_cell_key(table.cursor_coordinate).row_key.value)

    def show(self, candidates: Candidates, tickets: dict[str, str]) -> None:
        """Render every candidate; ``tickets`` describes the unused ticket held per one."""
        table = self.table
        every = candidates.ordered()
        shown = Selection(playable=True).apply(every) if self.playable else every
        put(self.counts, count_line(every, len(shown), self.playable))
        keep = {v.id for v in shown}
        for cid in [str(k.value) for k in table.rows if str(k.value) not in keep]:
            table.remove_row(cid)
        for view in shown:
            cells = row(view)
            if view.id in table.rows:
                for name, value in zip(COLUMNS, cells, strict=True):
                    table.update_cell(view.id, name, value, update_width=True)
            else:
                table.add_row(*cells, key=view.id)
        cid = self.selected
        if cid in candidates.views:
            put(self.detail, describe(candidates.views[cid], tickets.get(cid, "")))

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        event.stop()
        if event.row_key is not None and event.row_key.value is not None:
            self.post_message(self.Highlighted(str(event.row_key.value)))


def count_line(every: list[CandidateView], shown: int, playable: bool) -> str:
    """How many candidates in each state, and which are shown."""
    said = ", ".join(f"{n} {state}" for state, n in counts(every).items())
    which = f"{shown} playable shown [dim](f: all)[/]" if playable else "all shown"
    which += "" if playable else " [dim](f: the playable only)[/]"
    return f"{len(every)} candidates" + (f": {said}" if said else "") + f" · {which}"


def row(view: CandidateView) -> tuple[Text | str, ...]:
    style = fmt.STATE_STYLES.get(view.state, "")
    verdict = view.verdict or "-"
    return (
        view.id,
        str(view.generation),
        Text(view.state, style=style),
        f"{view.fitness:.0f}",
        fmt.trials(view),
        Text(verdict, style=fmt.STATE_STYLES.get(verdict, "")),
        fmt.speeds(view),
        fmt.outcome(view),
    )


def describe(view: CandidateView, ticket: str) -> str:
    """The detail pane: why the verdict, each trial, each execution, every transition."""
    lines = [
        f"[b]{view.id}[/] · generation {view.generation} · primary fitness "
        f"{view.fitness:.0f} · {fmt.state(view.state)}"
        f" · motion {view.motion_hash[:12]}",
    ]
    if view.reason:
        lines.append(f"Verdict: {view.verdict or '-'}: {escape(view.reason)}")
    for v in view.speeds:
        lines.append(
            f"  at speed {v.speed:g}: {fmt.state(v.verdict)} · {escape(v.reason)} · fitness to "
            f"hold {v.reference_fitness:.0f} · ball predicted {v.predicted_ball_dx:.2f} m"
        )
    if ticket:
        lines.append(f"[cyan]Ticket held: {escape(ticket)}[/]")
    if view.trials:
        lines.append(TRIAL_HEADER)
    for t in view.trials:
        e, s = t.episode, t.scenario
        cause = escape(e.fall_cause or "tilt")
        result = f"[red]fell ({cause})[/]" if e.fell else "stood"
        lines.append(
            f"{t.stage + 1:>5} {t.speed:>5g} {t.trial:>5} {fmt.engine(t.engine):<9} "
            f"{s.friction:>8.2f} {s.mass_scale:>5.2f} "
            f"{1000 * s.latency:>5.0f} ms {e.fitness:>8.0f} "
            f"{e.upright_time:>5.2f} s {e.ball_dx:>6.2f} m {e.max_tilt:>4.0f}°  {result}"
        )
    for x in view.executions:
        why = f": {escape(x.reason)}" if x.reason else ""
        tracking = (
            f" · tracking RMS {x.summary.rms_error:.3f} rad, max tilt {x.summary.max_tilt_deg:.0f}°"
            if x.summary.samples
            else ""
        )
        lines.append(
            f"Execution {x.id} on {x.robot} ({x.target}, speed {x.speed:g}): "
            f"{fmt.state(x.state)}{why}{tracking}"
        )
    for h in view.history:
        at = time.strftime("%H:%M:%S", time.localtime(h.time))
        step = f"{h.source} → {h.to}" if h.source else h.to
        lines.append(f"[dim]{at}[/] {step} ({escape(h.actor)}): {escape(h.cause)}")
    if not view.trials and view.state in PENDING:
        lines.append("Validation under way ...")
    return "\n".join(lines)
