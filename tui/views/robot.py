"""The Robot view: the bridge and NAOqi link, the robot's state, its pose as a stick
figure (front and side), the joint angles, and what an execute would do."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from rich.markup import escape
from rich.segment import Segment
from rich.style import Style
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.geometry import Region
from textual.message import Message
from textual.strip import Strip
from textual.widget import Widget
from textual.widgets import Static

from models.robot.joints import JOINT_NAMES
from models.vocab import Target
from models.wire.candidates import CandidateView
from models.wire.robot_protocol import Outcome, RobotState
from tui import figure, fmt
from tui.model import RobotPicture
from tui.presence import PRESENCE_KEY, Deadman
from tui.views import put
from tui.views.acting import ActingView

#: Smallest figure drawn (cells); it grows with the space it gets.
FIGURE_W, FIGURE_H = 16, 8
#: The joint table is rewritten at most this often (s): numbers at 20 Hz are a blur.
JOINTS_EVERY_S = 0.25


@dataclass(frozen=True)
class Controls:
    """What the operator has chosen and what the console is doing about it."""

    target: str  # the robot an execute goes to ("" if none is known)
    speed: float
    max_speed: float
    candidate: CandidateView | None
    #: The selected candidate's validated speeds this robot may run (what is offered).
    offered: tuple[float, ...]
    heartbeat: bool  # the console is sending the operator heartbeat
    note: str = ""  # the last refusal or stop, shown until the next execute
    #: Where the selected candidate stands on the target robot's speed ramp ("": no ramp).
    ramp: str = ""
    #: None: the target's kind is not known yet.
    deadman: Deadman | None = None
    #: The target robot's adaptation: the evolver's next play for it, or why none ("":
    #: not asked yet).
    adaptation: str = ""


class Figure(Widget):
    """A title line and rows of braille, drawn line by line: at 20 Hz a Static's
    content pipeline would cost the console most of its CPU."""

    def __init__(self, title: str, **kw: Any) -> None:
        super().__init__(**kw)
        self.title = title
        self.rows = ["(no pose)"]
        self._style = Style()

    def show(self, rows: list[str]) -> None:
        if rows != self.rows:
            self.rows = rows
            self.refresh()

    def render_lines(self, crop: Region) -> list[Strip]:
        self._style = self.rich_style  # once a repaint: it is dear, and the same per line
        return super().render_lines(crop)

    def render_line(self, y: int) -> Strip:
        width = self.size.width
        text = self.title if y == 0 else (self.rows[y - 1] if y <= len(self.rows) else "")
        return Strip([Segment(text[:width].ljust(width), self._style)], width)


class RobotView(ActingView, can_focus=True):
    """The target robot, and the keys that act on it (:class:`ActingView`, and the
    robot's adaptation: ask for its next play, play it): the view takes the focus
    itself, so its keys are live whenever it is shown."""

    BINDINGS: ClassVar[list[BindingType]] = [
        *ActingView.BINDINGS,
        Binding("s", "ask", "Suggest"),
        Binding("p", "play", "Play suggestion"),
        Binding("A", "auto", "Auto"),
    ]

    class Suggest(Message):
        """Ask the evolver for the target robot's next play, from its own plays."""

    class Play(Message):
        """Run the target robot's suggested play (a ticket, as any execution)."""

    class Auto(Message):
        """Switch auto mode on the target robot on or off (:mod:`tui.auto`)."""

    def action_ask(self) -> None:
        self.post_message(self.Suggest())

    def action_play(self) -> None:
        self.post_message(self.Play())

    def action_auto(self) -> None:
        self.post_message(self.Auto())

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        # Held, not queried: updates may arrive while the app tears the screen down.
        self.status_line = Static("No robot yet: no bridge announced one.", id="robot-summary")
        self.controls_line = Static("", id="robot-controls")
        self.front = Figure("front", id="figure-front", classes="figure")
        self.side = Figure("side", id="figure-side", classes="figure")
        self.angles = Static("", id="joints", markup=False)
        self._joints_at = float("-inf")

    def compose(self) -> ComposeResult:
        yield self.status_line
        yield self.controls_line
        with Horizontal(id="robot-body"):
            yield self.front
            yield self.side
            yield self.angles

    def show(
        self,
        robot: RobotPicture | None,
        running: Outcome | None,
        c: Controls,
        now: float,
        pose: bool = True,
    ) -> None:
        """Render it all, or (``pose=False``, after a key) all but the figure and joints."""
        put(self.status_line, summary(robot, now))
        put(self.controls_line, controls(robot, running, c))
        if not pose:
            return
        state = robot.state if robot is not None else None
        front, side = self.front, self.side
        if state is None or not state.joints:
            front.show(["(no pose)"])
            side.show(["(no pose)"])
            put(self.angles, "")
            return
        points = figure.pose_points(state.joints, state.imu)
        width = max(FIGURE_W, front.content_size.width)
        height = max(FIGURE_H, front.content_size.height - 1)
        front.show(figure.draw(points, "front", width, height))
        side.show(figure.draw(points, "side", width, height))
        front.set_class(state.fallen, "fallen")
        side.set_class(state.fallen, "fallen")
        if abs(now - self._joints_at) >= JOINTS_EVERY_S:
            self._joints_at = now
            put(self.angles, joints(state))


def summary(robot: RobotPicture | None, now: float) -> str:
    if robot is None:
        return "[b red]No bridge[/] has announced a robot: is dualsim-bridge running?"
    head = f"Robot [b]{robot.name}[/]"
    if not robot.present:
        return f"{head} · [b red]bridge gone[/] (its liveliness token disappeared)"
    s = robot.state
    if s is None:
        return f"{head} · bridge up · waiting for its state ..."
    silent = robot.silent_for(now)
    kind = "mock robot" if s.target == Target.MOCK else "[b]real NAO[/]"
    parts = [f"{head} ({kind}) · bridge up"]
    if silent is not None:
        parts.append(f"[b red]no state for {silent:.0f} s[/]")
    if s.estop:
        parts.append(f"[b red]E-STOP LATCHED ({escape(s.estop)}) — ctrl+r to reset[/]")
    if not s.connected:
        parts.append("[b red]NAOqi link down[/]")
        return " · ".join(parts)
    parts.append("NAOqi connected")
    parts.append("[b red]FALLEN — press u to stand up[/]" if s.fallen else "[green]standing[/]")
    imu = f"IMU x {_deg(s.imu[0]):+.1f}° y {_deg(s.imu[1]):+.1f}°" if len(s.imu) == 2 else "no IMU"
    parts.append(f"tilt {s.tilt:.1f}° · {imu}")
    if s.stiffness:
        low = min(s.stiffness)
        parts.append(f"stiffness {low:.2f}" if low >= 0.5 else f"[b red]stiffness {low:.2f}[/]")
    return " · ".join(parts) + health(s)


def health(s: RobotState) -> str:
    """The robot's health line: the hottest motor and the falls of the last hour, and in
    red why the bridge would refuse to execute ("" from a bridge that does not say)."""
    if not s.hottest_joint:
        return ""
    falls = f"{s.falls_last_hour} fall{'s' if s.falls_last_hour != 1 else ''} in the last hour"
    line = f"\nHealth: hottest motor {escape(s.hottest_joint)} {s.max_temperature:.0f} °C · {falls}"
    return line + (f" · [b red]executions refused: {escape(s.health)}[/]" if s.health else "")


def controls(robot: RobotPicture | None, running: Outcome | None, c: Controls) -> str:
    target = c.target or "[red]none[/]"
    kind = robot.state.target if robot is not None and robot.state is not None else ""
    if kind == Target.NAO:
        target += " [b red](REAL NAO: asks to confirm)[/]"
    cand = c.candidate
    picked = (
        f"{cand.id} {fmt.state(cand.state)}"
        if cand
        else "[dim]none (select one in the Gate view)[/]"
    )
    if cand is None:
        offer = ""
    elif c.offered:
        offer = f", offered: {', '.join(f'{s:g}' for s in c.offered)}"
    else:
        offer = ", [b red]none offered for it[/]"
    speed = f"[b]{c.speed:g}[/]" if not cand or c.speed in c.offered else f"[b red]{c.speed:g}[/]"
    lines = [
        f"Target [b]{target}[/] [dim](t)[/] · speed {speed} (max {c.max_speed:g}{offer}) "
        f"[dim](- +)[/] · candidate {picked} [dim](e executes)[/]"
    ]
    if cand is not None and c.ramp:
        lines.append(f"[dim]{c.ramp}[/]")
    if running is not None:
        bar = "█" * round(20 * running.progress) + "░" * (20 - round(20 * running.progress))
        lines.append(
            f"[b yellow]Executing[/] {running.execution} ({running.candidate}, speed "
            f"{running.speed:g}) {bar} {100 * running.progress:.0f}%"
        )
    state = robot.state if robot is not None else None
    if c.deadman is not None:
        lines.append(deadman(c.deadman))
    if c.heartbeat:
        age = state.heartbeat_age if state is not None else -1.0
        seen = f"the bridge saw it {age:.2f} s ago" if age >= 0 else "not seen by the bridge yet"
        lines.append(f"[b green]♥ Sending the operator heartbeat[/] ({seen})")
    if c.adaptation:
        lines.append(f"Adaptation [dim](s asks, p plays, A auto)[/]: {escape(c.adaptation)}")
    if c.note:
        lines.append(escape(c.note))
    return "\n".join(lines)


def deadman(d: Deadman) -> str:
    if not d.presence:
        return "[dim]dead-man: console alive (mock)[/]"
    held = "[b green]held[/]" if d.present else "not held"
    line = f"dead-man: [b]hold {PRESENCE_KEY}[/] while it moves ({held}; let go and it stops)"
    if d.waiting:
        line += f"\n[b yellow]Hold {PRESENCE_KEY} now: the robot moves only while you do[/]"
    return line


def joints(state: RobotState) -> str:
    """Two columns of joint angles (deg) with their stiffness."""
    rows = []
    half = (len(JOINT_NAMES) + 1) // 2
    stiff = state.stiffness or [0.0] * len(JOINT_NAMES)
    for i in range(half):
        cells = []
        for j in (i, i + half):
            if j < len(JOINT_NAMES):
                cells.append(f"{JOINT_NAMES[j]:<15}{_deg(state.joints[j]):>7.1f}° {stiff[j]:.1f}")
        rows.append("   ".join(cells))
    return "joint           angle stiff\n" + "\n".join(rows)


def _deg(rad: float) -> float:
    return rad * 57.29577951308232
