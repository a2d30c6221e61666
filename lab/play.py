"""The lab's verbs that play a run's candidates on local workers: ``study`` (on
realities, as the gate's evidence, stored in the run store), ``ablate`` (one reality
taken apart, as a diagnosis, printed), ``rejudge`` (under another gate, in a copy of
the store) and ``elites`` (the repertoire's elites judged by the run's gate, in a copy)."""

from __future__ import annotations

import argparse
import json
import logging
import os
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from evolver.gate.offline import PoolsAt
from evolver.gate.service import Gate
from evolver.gate.tables import Candidate, GateStore
from evolver.progress_bar import StudyProgress
from evolver.store import RunStore
from evolver.store_access import exclusive
from lab.ablation import check, format_ablation, run_ablation
from lab.elites import copy_with_elites
from lab.rejudge import comparison, comparison_text, copy_for, rejudge_all, validated_per_speed
from lab.study import format_table, play, study_table
from models.checks import integer, number
from models.errors import InputError
from models.gate.speeds import speed_text
from models.gate.tickets import load_or_create_key
from models.runconfig import RunConfig
from models.task.ablation import ablations
from models.task.reality import fleet, reality, reality_table, shipped
from runtime.cli import was_positional

log = logging.getLogger("lab")

Command = Callable[..., argparse.ArgumentParser]


def _play_arguments(p: argparse.ArgumentParser, repeats: int) -> None:
    p.add_argument(
        "--speed",
        action="append",
        type=float,
        metavar="S",
        help="a speed to play at (repeatable; default: the speeds the gate validates)",
    )
    p.add_argument(
        "--repeats",
        type=int,
        default=repeats,
        metavar="N",
        help=f"seeded plays of each (default {repeats})",
    )
    _output_and_workers(p)


def _output_and_workers(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument(
        "--local-workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="local workers per engine family (default: one per core)",
    )


def add_play_commands(command: Command) -> None:
    """The three subcommands, made by the lab CLI's ``command`` (which adds --db and
    the Zenoh options)."""
    study = command(
        "study",
        "every candidate on every reality at every speed, N times: the gate's verdict per "
        "speed against what reality did, with 95-percent Wilson intervals and the lift",
    )
    study.add_argument(
        "--reality",
        action="append",
        metavar="FILE|NAME",
        help="a reality file, or a shipped one's name (repeatable; default: the shipped "
        f"fleet: {', '.join(shipped())})",
    )
    study.add_argument(
        "--candidate",
        action="append",
        metavar="ID",
        help="play only this candidate (repeatable; default every one)",
    )
    study.add_argument(
        "--skip-played",
        action="store_true",
        help="play only what the store has no --repeats plays of yet (a candidate on a "
        "reality at a speed): an interrupted study, or candidates added since, go on "
        "where the store left off",
    )
    _play_arguments(study, 3)
    ablate = command(
        "ablate",
        "which of a reality's differences from the model refuses the kicks: every "
        "candidate on the reality as it is, then with each section of its file, and each "
        "key of a section with several, left out in turn (so the model's own; for "
        "[physics], the reality format's default; [sensors] is not played: its noise "
        "reaches only the mock robot). Transfers per variant, of every candidate the gate "
        "judged and of those validated at that speed, and the change from the reality as "
        "it is. The plays are printed, not stored: the study table and the "
        "predictor see only the realities themselves",
    )
    ablate.add_argument(
        "--reality",
        required=True,
        metavar="FILE|NAME",
        help="the reality: a reality file, or a shipped one's name",
    )
    was_positional(ablate, "reality", "--reality FILE|NAME")
    _play_arguments(ablate, 1)
    rejudge = command(
        "rejudge",
        "judge a finished run's candidates again under another [gate], in a copy of the "
        "store: the "
        "same evolution, primary plays and robot executions, and the study plays unless "
        "the gate's settle changed; the candidates an operator rejected, or under "
        "execution, stay as they are. Prints validated candidates per speed before and "
        "after. The copy is a run of its own id; the original store is only read. An "
        "interrupted rejudge is finished by dualsim-evolver run --db INTO --run-file FILE "
        "--resume --serve",
    )
    rejudge.add_argument(
        "--run-file",
        type=Path,
        required=True,
        metavar="FILE",
        help="a run file (TOML, as dualsim-evolver run --run-file takes) that differs from "
        "the run's config only in [gate]",
    )
    rejudge.add_argument("--into", type=Path, required=True, help="the copy (a new file)")
    rejudge.add_argument(
        "--operator", default="operator", help="who rejudged (recorded in the copy)"
    )
    _output_and_workers(rejudge)
    elites = command(
        "elites",
        "judge a finished run's repertoire with its own gate, in a copy of the store: the "
        "best --elites N elites at or above the gate's threshold (dualsim-lab repertoire "
        "shows them) become candidates there (ids e<generation>-<hash>) and are validated "
        "per speed as a generation's best is, so a study and dualsim-lab adapt can play a "
        "pool of diverse kicks. Prints validated per speed, of the run's candidates and of "
        "the elites. The copy is a run of its own id; the original store is only read. An "
        "interrupted judging is finished by dualsim-evolver run --db INTO --resume --serve",
    )
    elites.add_argument("--into", type=Path, required=True, help="the copy (a new file)")
    elites.add_argument(
        "--elites",
        type=int,
        default=60,
        metavar="N",
        help="how many of the best elites to judge (default 60)",
    )
    elites.add_argument("--operator", default="operator", help="who asked (recorded in the copy)")
    _output_and_workers(elites)


def _checked(gate: Gate, args: argparse.Namespace) -> list[float]:
    speeds = list(dict.fromkeys(args.speed or gate.config.gate.speeds))
    for s in speeds:
        number("--speed", s, 0.01, 1.0)
    integer("--repeats", args.repeats, 1, 100)
    integer("--local-workers", args.local_workers, 1, 256)
    return speeds


def study(gate: Gate, args: argparse.Namespace, pools_at: PoolsAt) -> int:
    realities = [reality(r) for r in args.reality] if args.reality else fleet()
    speeds = _checked(gate, args)
    engines = list(dict.fromkeys(r.engine for r in realities))
    bar = StudyProgress()
    only = set(args.candidate or ())
    unknown = sorted(only - {c.id for c in gate.candidates.all()})
    if unknown:
        raise InputError(f"--candidate: no candidate {', '.join(unknown)} in {args.db}")
    skip = played(gate.candidates, args.repeats) if args.skip_played else set()
    with pools_at(engines, args.local_workers, ".study.log") as pools:
        rows = play(
            gate,
            pools,
            realities,
            speeds,
            args.repeats,
            bar,
            gate.candidates.put_study,
            skip,
            only,
        )
    bar.close()
    log.info("study: %d episodes on %d realities", len(rows), len(realities))
    result = study_table(gate.candidates, {(r.name, s) for r in realities for s in speeds})
    print(json.dumps(result) if args.json else format_table(result))
    return 0


def played(store: GateStore, repeats: int) -> set[tuple[str, str, float]]:
    """The (candidate, reality, speed) the store holds at least ``repeats`` plays of."""
    counts = Counter((r.candidate, r.reality, r.speed) for r in store.studies())
    return {key for key, n in counts.items() if n >= repeats}


def ablate(gate: Gate, args: argparse.Namespace, pools_at: PoolsAt) -> int:
    _, data = reality_table(args.reality)
    variants = ablations(data)
    speeds = _checked(gate, args)
    check(gate, speeds)
    bar = StudyProgress("ablation")
    with pools_at([variants[0].reality.engine], args.local_workers, ".study.log") as pools:
        result = run_ablation(gate, pools, variants, speeds, args.repeats, bar)
    bar.close()
    print(json.dumps(result) if args.json else format_ablation(result))
    return 0


def judge_copy(
    verb: str,
    config: RunConfig,
    run_id: str,
    args: argparse.Namespace,
    pools_at: PoolsAt,
    finish: str,
) -> tuple[list[Candidate], dict[float, list[str]]]:
    """Validate every candidate waiting in the copy ``args.into`` (run ``run_id`` under
    ``config``) on local workers, holding the copy's owner lock: the candidates left as
    they were, and the validated per speed. Stopped part way, it says that ``finish``
    (an evolver command) finishes it."""
    key = load_or_create_key(args.into.with_name(args.into.name + ".ticket-key"))
    bar = StudyProgress(verb, "candidates")
    with exclusive(args.into), RunStore(args.into) as store:
        try:
            with pools_at(list(config.gate.engines), args.local_workers, f".{verb}.log") as pools:
                copy = Gate(store, config, run_id, key, pools)
                left = rejudge_all(copy, args.operator, bar)
        except BaseException:
            log.error(
                "%s stopped; %s keeps what is judged so far, the rest waits: finish it with %s",
                verb,
                args.into,
                finish,
            )
            raise
        bar.close()
        return left, validated_per_speed(GateStore(store))


def rejudge(gate: Gate, args: argparse.Namespace, pools_at: PoolsAt) -> int:
    integer("--local-workers", args.local_workers, 1, 256)
    config = RunConfig.load(args.run_file)
    source = gate.candidates.store
    before = validated_per_speed(gate.candidates)
    copied = copy_for(source, args.into, config, args.operator)
    log.info(
        "copied %s to %s; [gate] changes: %s", args.db, args.into, "; ".join(copied.gate_changes)
    )
    finish = f"dualsim-evolver run --db {args.into} --run-file {args.run_file} --resume --serve"
    left, after = judge_copy("rejudge", config, copied.run_id, args, pools_at, finish)
    result = {
        "into": str(args.into),
        "run": copied.run_id,
        "gate_changes": copied.gate_changes,
        "studies_dropped": copied.studies_dropped,
        "left_as_they_were": [{"candidate": c.id, "state": c.state} for c in left],
        **comparison(before, after),
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"{args.into}: run {copied.run_id}, {gate.run_id}'s candidates judged under "
        f"{args.run_file}'s [gate]"
    )
    print("\n".join(f"  {c}" for c in copied.gate_changes))
    print(comparison_text(result))
    if copied.studies_dropped:
        print(f"  {copied.studies_dropped} study plays dropped (another settle): study again")
    for c in left:
        print(f"  {c.id} left {c.state}")
    return 0


def judge_elites(gate: Gate, args: argparse.Namespace, pools_at: PoolsAt) -> int:
    integer("--elites", args.elites, 1, 10_000)
    integer("--local-workers", args.local_workers, 1, 256)
    copied = copy_with_elites(gate.candidates.store, args.into, args.elites, args.operator)
    log.info("copied %s to %s with %d elites as candidates", args.db, args.into, len(copied.added))
    finish = f"dualsim-evolver run --db {args.into} --resume --serve"
    _, validated = judge_copy("elites", gate.config, copied.run_id, args, pools_at, finish)
    elite_ids = set(copied.added)
    speeds = [
        {
            "speed": s,
            "candidates": len([c for c in ids if c not in elite_ids]),
            "elites": len([c for c in ids if c in elite_ids]),
        }
        for s, ids in sorted(validated.items())
    ]
    result = {
        "into": str(args.into),
        "run": copied.run_id,
        "added": list(copied.added),
        "already_candidates": copied.already,
        "below_threshold": copied.below,
        "speeds": speeds,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print(
        f"{args.into}: run {copied.run_id}, {len(copied.added)} elites of {gate.run_id} judged "
        f"by its gate ({copied.already} already candidates, {copied.below} below the threshold)"
    )
    for row in speeds:
        print(
            f"  speed {speed_text(row['speed']):<5} validated: {row['candidates']:>3} of the "
            f"run's candidates, {row['elites']:>3} elites"
        )
    return 0


PLAY_COMMANDS = {"study": study, "ablate": ablate, "rejudge": rejudge, "elites": judge_elites}
