"""``dualsim-lab``: research on run stores, apart from what an operator does at the robot
(that is ``dualsim-gate``).

``study`` plays every candidate on reality profiles (the shipped fleet, or your own
files) at each speed, stores the plays and prints the paper's validation table with
intervals; ``ablate`` plays them on one reality with each of its differences from the
model left out in turn, to say which refuses the kicks (printed, not stored);
``rejudge`` judges a finished run's candidates again under another ``[gate]``, in a copy
of the store; ``elites`` judges a finished run's repertoire with its own gate, in a copy.
``predictor`` fits the transfer predictor on the stored outcomes of one or
more run stores, cross-validates it and keeps it, versioned, in the first, where the
gate applies it. ``repertoire`` shows the archive of diverse kicks a run's evaluations
make (coverage, QD-score, the elites). ``adapt`` simulates an operator adapting on
each studied reality from the study's plays: plays until the robot's best kick is found,
falls, by the adaptation model and beside it the gate's order, random and the prior
alone. ``bench NAME`` runs one benchmark; ``report``
draws a run's figures and tables.

A lab command never writes to a store an evolver is serving: ``study`` and
``predictor`` hold the store's owner lock while they write, and refuse (exit 2) while an
evolver holds it; ``ablate``, ``repertoire`` and ``adapt`` only read, ``rejudge`` and
``elites`` write a copy of their own.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import logging
import sys
from pathlib import Path

from evolver.gate.offline import offline_gate, owned, worker_session
from evolver.gate.tables import GateStore
from evolver.pool.local import WorkerStartError
from evolver.search.repertoire import build, offers_of
from evolver.store import RunStore
from lab.adapt import adaptation, format_adaptation
from lab.play import PLAY_COMMANDS, add_play_commands
from lab.repertoire import format_repertoire
from lab.report import cli as report_cli
from lab.training import report_text, train
from models.adaptation.suggest import BUDGET
from models.checks import integer, number
from models.errors import InputError
from runtime.cli import ExitCode, fail, run_command
from runtime.logs import setup_logging
from runtime.zenoh_cli import add_zenoh_arguments

PROG = "dualsim-lab"
log = logging.getLogger("lab")

#: ``bench NAME``: its module under :mod:`lab.bench` (each has its own ``main``) and what
#: it measures.
BENCHES = {
    "evaluators": ("evaluators", "evaluator speed per engine, against bare stepping"),
    "agreement": ("agreement", "do the two engines model the same robot? the battery"),
    "settings": ("settings_sweep", "each engine's physics settings, chosen from measurements"),
    "pool": ("pool", "the pool's cost and scaling on local workers, gate off and on"),
    "scale": ("scale", "the pool's own cost per evaluation with many zero-cost workers"),
    "robot": ("robot_timing", "a NAOqi call, the state rate, execute, e-stop to standstill"),
    "console": ("console", "the console's key-to-screen time, evolution running or not"),
}


#: The play verbs' one line in ``dualsim-lab --help`` (their own --help says it all).
SHORT = {
    "study": "play every candidate on realities; store the plays; print the validation table",
    "ablate": "which of a reality's differences from the model refuses the kicks (printed)",
    "rejudge": "judge a finished run's candidates again under another [gate], in a copy",
    "elites": "judge a finished run's repertoire elites with its own gate, in a copy",
}


def _bench_help() -> str:
    width = max(map(len, BENCHES))
    rows = "\n".join(f"  {name:<{width}}  {text}" for name, (_, text) in BENCHES.items())
    return (
        f"usage: {PROG} bench NAME [ARGS...]\n\nrun one benchmark; {PROG} bench NAME --help "
        f"gives its flags. Benchmarks:\n{rows}\n"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=__doc__.replace("``", ""),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name: str, text: str) -> argparse.ArgumentParser:
        """A verb that plays a run's candidates on local workers: the run store, and the
        Zenoh flags of the session it opens for them (they reach it on -l)."""
        p = sub.add_parser(name, help=SHORT[name], description=text)
        p.add_argument("--db", type=Path, required=True, help="the run store")
        p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
        add_zenoh_arguments(p)
        return p

    def reader(name: str, short: str, text: str) -> argparse.ArgumentParser:
        """A verb that only reads one run store (an evolver may be serving it)."""
        p = sub.add_parser(name, help=short, description=text)
        p.add_argument("--db", type=Path, required=True, help="the run store")
        p.add_argument("--json", action="store_true", help="one JSON object on stdout")
        p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
        return p

    add_play_commands(command)
    text = (
        "fit the transfer predictor on every stored study play and robot execution, print "
        "its figures cross-validated by reality (and by run), keep it in the first store "
        "(refused while an evolver serves that store: it is the store's only writer)"
    )
    predictor = sub.add_parser("predictor", help="fit the transfer predictor", description=text)
    predictor.add_argument(
        "--db", type=Path, action="append", required=True, help="a run store (repeatable)"
    )
    predictor.add_argument(
        "--hold-out",
        action="append",
        default=[],
        metavar="NAME",
        help="a reality to judge the predictor on after training without it (repeatable)",
    )
    predictor.add_argument("--json", action="store_true", help="one JSON object on stdout")
    predictor.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    text = (
        "the repertoire a run's evaluations make: every genome the primary engine played "
        "in all of the run's worlds, kept by a grid archive (pyribs) over the kick's ball "
        "direction, peak torso lean and least support margin, the best of each cell; "
        "reads the store (an evolver may be serving it)"
    )
    repertoire = reader("repertoire", "the archive of diverse kicks a run's evaluations make", text)
    repertoire.add_argument("--top", type=int, default=20, help="elites printed (default 20)")
    text = (
        "the adaptation study: on each reality a study stored, at each speed, the operator "
        "is simulated from the study's plays (a play of a kick is one of its stored plays, "
        "drawn by a seeded stream): the adaptation model's suggestion, the gate's order "
        "(highest fitness first), a random order and the prior alone (highest predicted "
        "travel first), each to the stop rule, set against the oracle (the pool's best "
        "mean travel there); reads the store (an evolver may be serving it)"
    )
    adapt = reader("adapt", "how few plays on a robot find its best validated kick", text)
    adapt.add_argument(
        "--reality",
        action="append",
        metavar="FILE|NAME",
        help="a studied reality, by its name or its file (repeatable; default: every one "
        "the study stored)",
    )
    adapt.add_argument(
        "--speed",
        action="append",
        type=float,
        metavar="S",
        help="a speed (repeatable; default: those the study stored)",
    )
    adapt.add_argument(
        "--repeats", type=int, default=10, metavar="N", help="searches per strategy (default 10)"
    )
    adapt.add_argument(
        "--budget",
        type=int,
        default=BUDGET,
        metavar="N",
        help=f"plays at most per search (default {BUDGET})",
    )
    report = sub.add_parser(
        "report",
        help="a run's summary, figures and gate tables",
        description=report_cli.DESCRIPTION,
    )
    report_cli.add_arguments(report)
    names = ", ".join(BENCHES)
    sub.add_parser(
        "bench",
        help=f"run one benchmark (NAME: {names}; {PROG} bench --help lists them)",
        add_help=False,
    )
    return parser


def must_exist(db: Path) -> None:
    """A run store a verb reads: a missing one is an error, not a new empty store."""
    if not db.exists():
        raise InputError(f"{db}: no such file")


def _predictor(args: argparse.Namespace) -> int:
    for db in args.db:
        must_exist(db)
    with contextlib.ExitStack() as opened:
        opened.enter_context(owned(args.db[0], "the predictor is kept in the first store"))
        named = [(str(db), GateStore(opened.enter_context(RunStore(db)))) for db in args.db]
        _, report = train(named, args.hold_out)
    print(json.dumps(report) if args.json else "\n".join(report_text(report, args.hold_out)))
    return 0


def _play(args: argparse.Namespace) -> int:
    must_exist(args.db)
    verb = PLAY_COMMANDS[args.command]
    with RunStore(args.db) as store:
        gate = offline_gate(store, args.db)
        with worker_session(args, log, f"{PROG} {args.command}") as (_, pools_at):
            if args.command != "study":  # ablate prints, rejudge and elites write a copy
                return verb(gate, args, pools_at)
            with owned(args.db, "a study stores its plays"):
                return verb(gate, args, pools_at)


def _repertoire(args: argparse.Namespace) -> int:
    must_exist(args.db)
    with RunStore(args.db) as store:
        rep = build(offers_of(store))
    print(json.dumps(rep.to_dict()) if args.json else format_repertoire(rep, args.top))
    return 0


def _adapt(args: argparse.Namespace) -> int:
    must_exist(args.db)
    for s in args.speed or ():
        number("--speed", s, 0.01, 1.0)
    integer("--repeats", args.repeats, 1, 1000)
    integer("--budget", args.budget, 1, 1000)
    with RunStore(args.db) as store:
        result = adaptation(store, args.db, args.reality, args.speed, args.repeats, args.budget)
    print(json.dumps(result) if args.json else format_adaptation(result))
    return 0


def run(args: argparse.Namespace) -> int:
    if args.command == "adapt":
        return _adapt(args)
    if args.command == "repertoire":
        return _repertoire(args)
    if args.command == "predictor":
        return _predictor(args)
    if args.command == "report":
        return report_cli.report(args)
    return _play(args)


def bench(argv: list[str]) -> int:
    """``bench NAME ARGS...``: that benchmark's own command line, under this one's name."""
    if not argv or argv[0] in ("-h", "--help"):
        print(_bench_help(), end="")
        return ExitCode.OK if argv else ExitCode.BAD_INPUT
    if argv[0] not in BENCHES:
        said = f"bench {argv[0]!r}: no such benchmark (choose from {', '.join(BENCHES)})"
        return fail(PROG, said, ExitCode.BAD_INPUT)
    module = importlib.import_module(f"lab.bench.{BENCHES[argv[0]][0]}")
    return int(module.main(argv[1:]))


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    if words and words[0] == "bench":
        return bench(words[1:])
    args = build_parser().parse_args(words)
    setup_logging("lab", getattr(args, "verbose", False))
    return run_command(PROG, lambda: run(args), failures=(WorkerStartError,))


if __name__ == "__main__":
    sys.exit(main())
