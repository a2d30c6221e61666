"""The operator's side of the console without Textual or Zenoh: its requests, tickets,
heartbeat and replies, driven through a fake link (the real one needs a Zenoh session)."""

from __future__ import annotations

from models.errors import InputError
from models.gate.tickets import Ticket
from models.motion.keyframes import sample_kick
from models.wire.candidates import GateReply, GateRequest
from models.wire.robot_protocol import Accepted, EstopAck, ExecuteRequest, Outcome, Summary
from tui import operator as operator_module
from tui.heartbeat import Heartbeats
from tui.messages import EstopAnswered, ExecutionAnswered, GateAnswered, HoldNote, LinkNote
from tui.operator import Operator
from tui.options import ConsoleOptions
from tui.presence import Presence

MOTION = sample_kick()
CID, ROBOT = "c0005-0a1b2c3d", "mock"


def ticket(speed: float = 0.25, target: str = "mock", robot: str = ROBOT, expires: float = 1e12):
    return Ticket(MOTION.content_hash(), CID, target, robot, "demo", speed, 4.0, 0.3, expires,
                  "nonce", "sig")  # fmt: skip


class Heart(Heartbeats):
    """A heartbeat the bridge hears at once (a real bridge's state shows it within 0.1 s)."""

    def hold(self, robot: str, presence: bool = False) -> None:
        super().hold(robot, presence)
        self.saw(robot, 0.0)


class FakeLink:
    """The requests the operator makes of a link, answered as the evolver and a willing
    bridge would, and recorded."""

    def __init__(self) -> None:
        self.heart = Heart("tester", lambda *_: None, presence=Presence(1.0))
        self.asked: list[object] = []
        self.refuse = ""
        self.estops: list[str] = []

    def gate(self, request: GateRequest) -> GateAnswered:
        self.asked.append(request)
        t = ticket(request.speed, request.target, request.robot)
        return GateAnswered(
            request.verb, request.candidate, True, GateReply(ticket=t, motion=MOTION), ""
        )

    def execute(self, robot: str, request: ExecuteRequest) -> ExecutionAnswered:
        self.asked.append(request)
        if self.refuse:
            return ExecutionAnswered(robot, request.ticket.candidate, None, "robot", self.refuse)
        accepted = Accepted("x1", robot, request.ticket.candidate, request.speed, 20.0)
        return ExecutionAnswered(robot, request.ticket.candidate, accepted, "", "")

    def trigger_estop(self, reason: str) -> None:
        self.estops.append(reason)

    def stopper(self) -> None: ...
    def pump(self) -> None: ...
    def beat(self) -> None: ...
    def poll(self) -> None: ...


def connected(**options: object) -> tuple[Operator, FakeLink, list[object]]:
    link, posted = FakeLink(), []
    op = Operator(ConsoleOptions(operator="tester", **options), lambda *_: link)  # type: ignore[arg-type]
    op.attach(posted.append)
    assert op.connect() == (link.stopper, link.pump, link.beat, link.poll)
    return op, link, posted


def outcome(state: str) -> Outcome:
    return Outcome("x1", ROBOT, CID, "h", "mock", 0.25, state, 1.0, "", 0.0, Summary())


def test_an_execute_without_a_ticket_asks_the_gate_holds_the_heartbeat_and_the_bridge():
    op, link, posted = connected()
    job = op.execute(CID, ROBOT, "mock", 0.25)
    assert op.note == f"Sending {CID} to {ROBOT} at speed 0.25 ..."
    job()
    approve, run = link.asked
    assert (approve.verb, approve.candidate, approve.speed, approve.robot) == (
        "approve",
        CID,
        0.25,
        ROBOT,
    )
    assert approve.operator == "tester" and run.ticket.speed == 0.25 and run.motion == MOTION
    assert link.heart.holding == ROBOT and op.beating  # a mock: the console-alive dead-man
    answer = posted[-1]
    assert isinstance(answer, ExecutionAnswered) and answer.accepted is not None
    report = op.execution_answered(answer)
    assert op.ours == ["x1"] == op.running_ours() and "accepted execution x1" in op.note
    assert report.severity == "good" and not report.alert
    op.outcome(outcome("running"))
    assert link.heart.holding == ROBOT
    op.outcome(outcome("transferred"))  # its end lets the heartbeat go
    assert not link.heart.holding and not op.running_ours()
    assert op.note == "Execution x1: transferred"


def test_a_fitting_unused_ticket_is_used_and_one_for_another_speed_is_not():
    op, link, _ = connected()
    op.gate_answered(
        GateAnswered("approve", CID, True, GateReply(ticket=ticket(), motion=MOTION), "")
    )
    assert CID in op.tickets and "expires in" in op.ticket_notes(0.0)[CID]
    op.execute(CID, ROBOT, "mock", 0.25)()
    assert [type(a) for a in link.asked] == [ExecuteRequest]  # the gate was not asked again
    assert CID not in op.tickets
    op.tickets[CID] = (ticket(0.5), MOTION)
    op.execute(CID, ROBOT, "mock", 0.25)()
    assert isinstance(link.asked[1], GateRequest) and link.asked[1].speed == 0.25
    op.tickets[CID] = (ticket(expires=5.0), MOTION)
    assert op.ticket_notes(5.0) == {} and CID not in op.tickets  # expired: dropped


def test_a_refusal_lets_the_heartbeat_go_and_alerts_the_operator():
    op, link, posted = connected()
    link.refuse = "the robot is down"
    op.execute(CID, ROBOT, "mock", 0.25)()
    assert not link.heart.holding
    report = op.execution_answered(posted[-1])
    assert op.note == f"Refused by {ROBOT} (robot): the robot is down" and not op.ours
    assert (report.severity, report.alert, report.title) == (
        "error",
        "the robot is down",
        f"{ROBOT} refused (robot)",
    )


def test_on_a_nao_nothing_is_asked_of_the_bridge_unless_someone_holds_the_key(monkeypatch):
    monkeypatch.setattr(operator_module, "START_WAIT_S", 0.05)
    op, link, posted = connected()
    op.execute(CID, "nao1", "nao", 0.25)()
    assert [type(a) for a in link.asked] == [GateRequest]  # approved, never executed
    notes = [m.text for m in posted if isinstance(m, HoldNote)]
    assert notes == ["Hold h to run c0005-0a1b2c3d on nao1: it moves only while you do",
                     "Did not run c0005-0a1b2c3d on nao1: nobody held h within 0.05 s"]  # fmt: skip
    assert not link.heart.holding
    report = op.hold_noted(posted[-1])
    assert op.note == notes[-1] and report.alert == notes[-1]


def test_the_presence_key_holds_a_nao_motion():
    op, link, _ = connected()
    assert op.deadman("nao") is not None and op.deadman("nao").presence
    assert op.confirm_presence() and not op.confirm_presence()  # only the first shows news
    op.execute(CID, "nao1", "nao", 0.25)()
    assert isinstance(link.asked[-1], ExecuteRequest) and link.heart.holding == "nao1"
    assert op.deadman("nao").present and op.deadman("") is None


def test_the_estop_lets_go_and_goes_out_through_the_link_and_its_acks_are_reported():
    op, link, _ = connected()
    link.heart.hold(ROBOT)
    report = op.estop()
    assert link.estops == ["e-stop key pressed by tester"] and not link.heart.holding
    assert report.line == "E-STOP sent" and op.note == "E-STOP sent to every robot ..."
    report = op.estop_answered(EstopAnswered([EstopAck(ROBOT, True, "x1")], 0.02))
    assert op.note.startswith(f"E-STOP acknowledged by {ROBOT} (execution x1) in 20 ms")
    assert op.estop_answered(EstopAnswered([], 1.0)).alert == "E-STOP: no bridge acknowledged it!"


def test_without_a_link_requests_say_so_and_the_estop_says_it_was_not_sent():
    op, posted = Operator(ConsoleOptions()), []
    op.attach(posted.append)
    assert op.estop().severity == "error" and "could not be sent" in op.note
    op.execute(CID, ROBOT, "mock", 0.25)()
    op.approve(CID, "mock", 0.25, ROBOT)
    op.posture(ROBOT, "mock", "stand")
    op.reset(ROBOT)
    assert [m.text for m in posted] == [
        "no Zenoh session to execute with",
        "no Zenoh session for the gate",
        "no Zenoh session for a posture command",
        "no Zenoh session to reset the e-stop with",
    ]
    assert not op.must_stop_to_quit() and op.status() == [] and not op.beating


def test_a_link_that_does_not_open_is_said_and_gives_no_loops():
    def broken(*_: object) -> FakeLink:
        raise InputError("no such endpoint")

    op, posted = Operator(ConsoleOptions(), broken), []  # type: ignore[arg-type]
    op.attach(posted.append)
    assert op.connect() == () and op.link is None
    assert isinstance(posted[0], LinkNote) and posted[0].severity == "error"
    assert "no such endpoint" in posted[0].text


def test_a_bridge_gone_mid_hold_lets_the_heartbeat_go():
    op, link, _ = connected()
    link.heart.hold(ROBOT)
    op.robot_gone("other")
    assert link.heart.holding == ROBOT
    op.robot_gone(ROBOT)
    assert not link.heart.holding and "went away" in op.note


def test_a_gate_refusal_is_noted_and_alerted():
    op, _, _ = connected()
    report = op.gate_answered(GateAnswered("approve", CID, False, GateReply(), "not validated"))
    assert (
        report is not None and report.alert == "not validated" and report.title == "approve refused"
    )
    assert op.note == f"The gate refused approve of {CID}: not validated" and CID not in op.tickets
    assert op.gate_answered(GateAnswered("revalidate", CID, True, GateReply(), "")) is None
