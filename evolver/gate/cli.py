"""``dualsim-gate``: the gate from a shell, what an operator does at the robot.

``list``, ``ledger`` (a robot's executions, falls and joint load) and ``suggest`` (a
robot's next play, from its own measured plays) only read the run store, so they take
no Zenoh flags. ``approve``, ``reject`` and ``revalidate`` (each
given ``--candidate ID``) go to the running evolver over Zenoh when it answers, so it
stays the only writer; with no evolver running they act on the store directly
(``revalidate`` then starts local validator workers), holding its owner lock, and
refuse if an evolver holds it but does not answer. A ticket approved without an
evolver is honoured only once one serves the run (a bridge asks it whether the ticket
still stands). ``list --robot NAME`` predicts transfer on that robot with the store's
predictor, shifted by the robot's own outcomes. ``measure`` records the ball travel of a
play measured by hand, through the evolver as the acting verbs do. Research (the study,
the ablation, rejudge, the predictor's fitting) is ``dualsim-lab``: those verbs here are
refused with their new spelling.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from evolver.gate.adaptation import suggestion
from evolver.gate.api import GateAPI
from evolver.gate.ledger import format_ledger, ledger
from evolver.gate.measure_cli import measure_command
from evolver.gate.offline import PoolsAt, ask_evolver, offline_gate, owned, worker_session
from evolver.gate.predictor_model import describe
from evolver.gate.predictor_store import Predicted, predictions
from evolver.gate.service import Gate
from evolver.gate.tables import GateStore
from evolver.pool.local import WorkerStartError
from evolver.store import RunStore
from models.adaptation.suggest import BUDGET
from models.errors import InputError
from models.gate.selection import Selection, counts
from models.gate.speeds import speed_text
from models.vocab import TARGETS, CandidateState
from models.wire.candidates import CandidateView, GateReply, GateRequest
from models.wire.evaluation import decode_error
from models.wire.suggestion import MEASURE_VERB, SUGGEST_VERB, SuggestRequest
from runtime.cli import ExitCode, dropped, fail, run_command, was_positional
from runtime.logs import setup_logging
from runtime.zenoh_cli import ZENOH_FLAGS, add_zenoh_arguments

PROG = "dualsim-gate"
#: The research verbs this command once had, refused with their new spelling.
MOVED = {verb: f"dualsim-lab {verb}" for verb in ("study", "ablate", "rejudge", "predictor")}
log = logging.getLogger("gate")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=__doc__.replace("``", ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)

    #: What list and ledger do not take: they only read the store.
    reader = "it only reads the store: no Zenoh session, nothing recorded or signed"

    def command(
        name: str, text: str, candidate: bool = True, acts: bool = True
    ) -> argparse.ArgumentParser:
        """A verb; ``acts``: one that acts on a candidate, through the running evolver
        over Zenoh (or on the store), recording its operator."""
        p = sub.add_parser(name, help=text, description=text)
        if candidate:
            p.add_argument(
                "--candidate", required=True, metavar="ID", help="the candidate's id (see list)"
            )
        p.add_argument("--db", type=Path, required=True, help="the run store")
        if acts:
            p.add_argument("--operator", default="operator", help="who decides (recorded)")
        p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
        if acts:
            add_zenoh_arguments(p)
        else:
            dropped(p, ("--operator", "--ticket-key", *ZENOH_FLAGS), reader)
        if name in ("reject", "revalidate"):
            dropped(p, ("--ticket-key",), "only approve signs a ticket")
        if candidate:
            was_positional(p, "candidate", "--candidate ID")
        return p

    listing = command(
        "list", "every candidate with its state, verdict and trials", candidate=False, acts=False
    )
    listing.add_argument("--json", action="store_true", help="one JSON array on stdout")
    listing.add_argument(
        "--robot",
        help="predict transfer on this robot: the stored predictor shifted by the robot's "
        "own outcomes in the store (its executions), as far as they say",
    )
    listing.add_argument(
        "--state",
        action="append",
        choices=[str(c) for c in CandidateState],
        default=[],
        help="only candidates in this state (repeatable)",
    )
    listing.add_argument(
        "--validated-at", type=float, metavar="S", help="only candidates validated at speed S"
    )
    listing.add_argument(
        "--top", type=int, metavar="N", help="only the N of highest primary fitness, best first"
    )
    listing.add_argument(
        "--count",
        action="store_true",
        help="only how many there are in each state (of those chosen)",
    )
    approve = command("approve", "approve a validated candidate and print its execution ticket")
    approve.add_argument(
        "--ticket-key",
        type=Path,
        metavar="FILE",
        help="the run's ticket key, that signs the ticket (default: <db>.ticket-key)",
    )
    approve.add_argument(
        "--target", choices=TARGETS, required=True, help="what the robot is: a mock or a NAO"
    )
    approve.add_argument("--speed", type=float, required=True, help="speed factor, e.g. 0.25")
    approve.add_argument(
        "--robot",
        required=True,
        help="the robot (its bridge's --robot) the ticket is for: only that robot runs it, "
        "and its speed ramp decides the speeds open",
    )
    ledger = command(
        "ledger",
        "a robot's history: every execution (candidate, speed, operator, outcome, tracking "
        "error, tilt, hottest motor, largest current), falls per day, each joint's load",
        candidate=False,
        acts=False,
    )
    ledger.add_argument(
        "--robot",
        help="the robot (its bridge's --robot); default: the only one with executions, or "
        "list them",
    )
    ledger.add_argument("--json", action="store_true", help="one JSON object on stdout")
    suggest = command(
        SUGGEST_VERB,
        "the next kick to play on a robot, from its own measured plays: candidate, speed, "
        "predicted ball travel with its 95%% interval, P(fall), plays so far, stop or go",
        candidate=False,
        acts=False,
    )
    suggest.add_argument(
        "--robot", required=True, help="the robot (its bridge's --robot) whose plays decide"
    )
    suggest.add_argument(
        "--speed",
        type=float,
        default=0.0,
        help="the speed to adapt at, one the gate judges (default: the ramp's first step)",
    )
    suggest.add_argument(
        "--budget",
        type=int,
        default=BUDGET,
        help=f"stop after this many plays at the speed (default {BUDGET})",
    )
    suggest.add_argument("--json", action="store_true", help="one JSON object on stdout")
    measured = command(
        MEASURE_VERB,
        "record how far the ball went forward in one of a robot's plays, measured by hand "
        "(a NAO measures none): the play then counts for that robot's suggestions",
        candidate=False,
    )
    measured.add_argument("--robot", required=True, help="the robot (its bridge's --robot)")
    measured.add_argument(
        "--execution", required=True, metavar="ID", help="the play (see ledger --robot NAME)"
    )
    measured.add_argument(
        "--ball", type=float, required=True, metavar="M", help="metres forward (0: it did not move)"
    )
    reject = command("reject", "take a candidate out of the running")
    reject.add_argument("--reason", default="", help="why (recorded)")
    command("revalidate", "run the validation chain again")
    return parser


def _predicted(v: CandidateView, predicted: Predicted, robot: str) -> dict[str, Any]:
    speeds = [{"speed": s.speed, "probability": predicted.p.get((v.id, s.speed))} for s in v.speeds]
    on = (
        {
            "robot": robot,
            "robot_outcomes": predicted.robot_outcomes,
            "robot_shift": predicted.robot_shift,
        }
        if robot
        else {}
    )
    return {"predicted_transfer": {"model_version": predicted.version, **on, "speeds": speeds}}


def _print_list(
    views: list[CandidateView], as_json: bool, predicted: Predicted | None, robot: str = ""
) -> None:
    """The listing; with a stored predictor, each judged speed's P(transfer) too (in
    JSON as ``predicted_transfer`` beside the candidate view's own keys; for a robot,
    with its name, its outcomes and the logit shift they gave)."""
    if as_json:
        extra = (lambda v: _predicted(v, predicted, robot)) if predicted is not None else None
        print(json.dumps([v.to_dict() | (extra(v) if extra else {}) for v in views]))
        return
    version, p = (predicted.version, predicted.p) if predicted is not None else (0, {})
    head = f"{'candidate':<16} {'gen':>4} {'primary':>8} {'state':<11} {'verdict':<10}"
    said = "; p = predicted transfer, model v" + str(version) if predicted is not None else ""
    print(f"{head} per speed: verdict (falls in its trials{said})")
    for v in views:
        per_speed = "  ".join(
            f"{speed_text(s.speed)}: {s.verdict}"
            f" ({sum(t.episode.fell for t in v.trials if t.speed == s.speed)}"
            f"/{sum(t.speed == s.speed for t in v.trials)} fell"
            + ("" if (v.id, s.speed) not in p else f"; p {p[(v.id, s.speed)]:.2f}")
            + ")"
            for s in v.speeds
        )
        print(
            f"{v.id:<16} {v.generation:>4} {v.fitness:8.0f} {v.state:<11} "
            f"{v.verdict or '-':<10} {per_speed}"
        )


def _print_counts(views: list[CandidateView], as_json: bool) -> None:
    by_state = counts(views)
    if as_json:
        print(json.dumps({"total": len(views), "by_state": by_state}))
        return
    said = ", ".join(f"{n} {state}" for state, n in by_state.items())
    print(f"{len(views)} candidates" + (f": {said}" if said else ""))


def _offline(
    store: RunStore, args: argparse.Namespace, pools_at: PoolsAt, gate: Gate, request: GateRequest
) -> tuple[bool, Any]:
    """Act on the store directly: no evolver is running to do it."""
    if request.verb != "revalidate":
        ok, payload = GateAPI.handle_with(gate, request)
        return ok, GateReply.decode(payload) if ok else decode_error(payload)
    with pools_at(list(gate.config.gate.engines), 1, ".gate.log") as pools:
        gate = offline_gate(store, args.db, getattr(args, "ticket_key", None), pools)
        gate.revalidate(request.candidate, request.operator)
        validated = gate.validate(request.candidate, request.operator)
        return True, GateReply(candidate=gate.view(validated))


def _robot_line(robot: str, predicted: Predicted | None) -> str:
    """What the listing's p rests on for ``robot`` (its shift and outcomes, if a model)."""
    if predicted is None:
        return f"{robot}: no predictor model in the store (fit one: dualsim-lab predictor)"
    if predicted.robot_outcomes == 0:
        return f"{robot}: no outcomes on it yet; p is the fleet's"
    said = describe(predicted.robot_shift, predicted.robot_outcomes)
    return f"{robot}: {said}; p is shifted by that"


def _ledger(store: GateStore, args: argparse.Namespace) -> int:
    robot = args.robot
    if robot is None:
        robots = store.robots()
        if len(robots) != 1:
            if args.json:
                print(json.dumps(robots))
            elif robots:
                print(f"robots with executions: {', '.join(robots)}; choose one with --robot")
            else:
                print(f"{args.db}: no executions stored")
            return 0
        robot = robots[0]
    result = ledger(store, robot)
    print(json.dumps(result) if args.json else format_ledger(result))
    return 0


def run(args: argparse.Namespace) -> int:
    if not args.db.exists():
        raise InputError(f"{args.db}: no such file")
    with RunStore(args.db) as store:
        gate = offline_gate(store, args.db, getattr(args, "ticket_key", None))
        if args.command == "list":
            chosen = Selection(tuple(args.state), args.validated_at, args.top).apply(gate.listing())
            if args.count:
                _print_counts(chosen, args.json)
                return 0
            predicted = predictions(gate.candidates, args.robot or "")
            if args.robot and not args.json:
                print(_robot_line(args.robot, predicted))
            _print_list(chosen, args.json, predicted, args.robot or "")
            return 0
        if args.command == "ledger":
            return _ledger(gate.candidates, args)
        if args.command == MEASURE_VERB:
            return measure_command(args, gate)
        if args.command == SUGGEST_VERB:
            reply = suggestion(gate, SuggestRequest(args.robot, args.speed, args.budget))
            print(json.dumps(reply.to_dict()) if args.json else reply.text())
            return 0
        # Reach a running evolver, and be reachable by local workers of our own.
        with worker_session(args, log, f"dualsim-gate {args.command}") as (session, pools_at):
            request = GateRequest(
                args.command,
                args.candidate,
                getattr(args, "target", ""),
                getattr(args, "speed", 0.0),
                getattr(args, "reason", ""),
                args.operator,
                getattr(args, "robot", ""),
            )
            answer = ask_evolver(
                session, gate.run_id, request.verb, request.encode(), GateReply.decode
            )
            if answer is None:
                with owned(args.db, f"no evolver answered {args.command} for run {gate.run_id}"):
                    log.info("no evolver answers for run %s; acting on %s", gate.run_id, args.db)
                    answer = _offline(store, args, pools_at, gate, request)
    _, body = answer
    if not isinstance(body, GateReply):  # the refusal
        return fail(PROG, f"refused: {body}")
    print(json.dumps(body.to_dict()))
    return 0


def moved(argv: list[str]) -> str | None:
    """The new spelling of a research verb this command no longer has, if ``argv`` names
    one (its first word that is not an option)."""
    verb = next((a for a in argv if not a.startswith("-")), None)
    return MOVED.get(verb or "")


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    spelling = moved(words)
    if spelling is not None:
        said = f"{PROG} {spelling.split()[-1]} moved: use {spelling} (see {spelling} --help)"
        return fail(PROG, said, ExitCode.BAD_INPUT)
    args = build_parser().parse_args(words)
    setup_logging("gate", args.verbose)
    return run_command(PROG, lambda: run(args), failures=(WorkerStartError,))


if __name__ == "__main__":
    sys.exit(main())
