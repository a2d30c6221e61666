"""The Run view: where the evolution stands, best and mean fitness per generation (the
paper's Fig. 2), and the worker pool."""

from __future__ import annotations

from typing import Any

from textual.app import ComposeResult, RenderResult
from textual.containers import Vertical
from textual.widgets import DataTable, Static
from textual_plotext import PlotextPlot

from models.runconfig import SEARCH_NAMES
from models.vocab import RunState, WorkerRole
from tui import fmt
from tui.model import RunPicture
from tui.views import put


class FitnessPlot(PlotextPlot):
    """A plotext plot that is built again only when its data or size changed: a build
    costs tens of milliseconds, and the widget is repainted far more often."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.version = 0
        self._key: tuple[object, ...] = ()
        self._built: RenderResult = ""

    def render(self) -> RenderResult:
        key = (self.size, self.version, self.app.theme)
        if key != self._key:
            self._key, self._built = key, super().render()
        return self._built


WORKER_COLUMNS = ("worker", "role", "engine", "host", "alive", "eval/s", "evaluations", "failed")


class RunView(Vertical):
    def __init__(self, demo_note: str = "", **kw: Any) -> None:
        super().__init__(**kw)
        self._demo_note = demo_note
        self._plotted = -1
        # Held, not queried: updates may arrive while the app tears the screen down.
        self.status_line = Static("Looking for an evolver ...", id="run-summary")
        self.plot = FitnessPlot(id="fitness-plot")
        self.pool_table: DataTable = DataTable(id="workers", cursor_type="none", zebra_stripes=True)
        self.pool_table.add_columns(*WORKER_COLUMNS)

    def compose(self) -> ComposeResult:
        yield Static(self._demo_note, id="demo-note", classes="" if self._demo_note else "hidden")
        yield self.status_line
        yield self.plot
        yield self.pool_table

    def show(self, run: RunPicture, engines: dict[str, str], now: float) -> None:
        """Render ``run``; ``engines`` maps worker ids to the engine their token names."""
        put(self.status_line, summary(run, now))
        self._plot(run)
        table = self.pool_table
        table.clear()
        for w in run.workers:
            wid = str(w.get("id", "?"))
            role = str(w.get("role", ""))
            engine = engines.get(wid) or (
                run.engine if role == WorkerRole.PRIMARY else role_engine(role)
            )
            table.add_row(
                wid,
                role,
                fmt.engine(engine),
                str(w.get("host", "")),
                "yes" if w.get("alive") else "[red]gone[/]",
                f"{float(w.get('evals_per_s', 0.0)):.1f}",
                str(w.get("evaluations", 0)),
                str(w.get("failures", 0)),
            )

    def _plot(self, run: RunPicture) -> None:
        if len(run.history) == self._plotted:
            return
        self._plotted = len(run.history)
        widget = self.plot
        plt = widget.plt
        plt.clear_data()
        plt.title("fitness per generation")
        plt.xlabel("generation")
        if run.history:
            x = [p.generation for p in run.history]
            plt.plot(x, [p.best for p in run.history], label="best", color="green")
            plt.plot(x, [p.mean for p in run.history], label="mean", color="cyan")
        widget.version += 1
        widget.refresh()


def role_engine(role: str) -> str:
    """``validation (bullet)`` -> ``bullet``."""
    return role.partition("(")[2].rstrip(")") if "(" in role else ""


def summary(run: RunPicture, now: float) -> str:
    if run.answered_at is None:
        if run.evolver_lost(now):
            return "[b red]No evolver[/] answers on the run status key: is dualsim-evolver running?"
        return "Looking for an evolver ..."
    lost = (
        f"  [b red]evolver silent for {fmt.duration(now - run.unanswered_since)}[/]"
        if run.evolver_lost(now) and run.unanswered_since is not None
        else ""
    )
    gate = run.config.get("gate", {})
    search = run.config.get("search", "ga")  # an evolver from before the choice ran the GA
    head = (
        f"Run [b]{run.run}[/] · {run.state} · {fmt.engine(run.engine)} primary · "
        f"{SEARCH_NAMES.get(search, search)} · population {run.config.get('population', '?')} · "
        f"gate from fitness {gate.get('threshold', '?')}{lost}"
    )
    p = run.latest
    if p is None:
        return f"{head}\nNo generation finished yet."
    return (
        f"{head}\n[b]{p.generation + 1}/{p.generations}[/] generations · best "
        f"[b green]{p.best:.0f}[/] · mean {p.mean:.0f} · worst {p.worst:.0f} · "
        f"{p.evals_per_s:.1f} eval/s · "
        f"{p.evaluations} evaluated, {p.cached} cached · {p.workers} workers · "
        f"ETA {fmt.duration(p.eta_s) if run.state == RunState.RUNNING else '-'}"
    )
