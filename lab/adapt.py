"""``dualsim-lab adapt``: the adaptation study, offline. On each reality and speed a
study stored (``dualsim-lab study``), the operator is simulated: the pool is the kicks
validated at that speed that the study played there, a play of a kick is one of its
stored plays, drawn by a seeded stream; the model's suggestion, the gate's order, a
random order and the gate's prediction alone each search, ``repeats`` times, and each
search is set against the reality's oracle (docs/design.md, "Adaptation on the
robot")."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from evolver.gate.tables import Candidate, GateStore, StudyRow
from evolver.search.repertoire import descriptors_of
from evolver.store import RunStore
from lab.adapt_search import ORACLE_SHARE, Cell, outcome, search
from lab.study import Rate
from models.adaptation.pool import Kick, Play
from models.errors import InputError
from models.gate.speeds import SpeedVerdict, at_speed, same_speed, speed_text
from models.task.reality import reality
from models.vocab import Strategy, Verdict


def _named(given: str, stored: set[str]) -> str:
    """A reality as the study stored it: its name, or the name in its file."""
    return given if given in stored else reality(given).name


def _refusal(db: Path, name: str, speed: float | None) -> InputError:
    at = "" if speed is None else f" at speed {speed_text(speed)}"
    flags = f"--reality {name}" + ("" if speed is None else f" --speed {speed_text(speed)}")
    return InputError(
        f"{db} holds no study plays of {name}{at}: play them first with "
        f"dualsim-lab study --db {db} {flags}"
    )


def cells(
    runs: RunStore,
    db: Path,
    realities: Sequence[str] | None,
    speeds: Sequence[float] | None,
) -> list[Cell]:
    """Each requested reality at each requested speed (default: those the study
    stored), with its pool; refused, naming the study command, where none was played."""
    gate = GateStore(runs)
    rows = gate.studies()
    stored = {r.reality for r in rows}
    if not rows:
        raise InputError(f"{db} holds no study plays: play them first with dualsim-lab study")
    names = sorted(stored) if not realities else [_named(r, stored) for r in realities]
    places = descriptors_of(runs)
    candidates = {c.id: c for c in gate.all()}
    verdicts = {c: gate.speeds(c) for c in candidates}
    out = []
    for name in dict.fromkeys(names):
        here = [r for r in rows if r.reality == name]
        if not here:
            raise _refusal(db, name, None)
        for speed in dict.fromkeys(speeds or sorted({r.speed for r in here})):
            at = [r for r in here if same_speed(r.speed, speed)]
            if not at:
                raise _refusal(db, name, speed)
            out.append(_cell(name, speed, at, candidates, verdicts, places))
    return out


def _cell(
    name: str,
    speed: float,
    rows: list[StudyRow],
    candidates: dict[str, Candidate],
    verdicts: dict[str, tuple[SpeedVerdict, ...]],
    places: dict[str, tuple[float, float, float]],
) -> Cell:
    stored: dict[str, list[Play]] = {}
    for r in rows:
        stored.setdefault(r.candidate, []).append(
            Play(r.candidate, r.episode.ball_dx, r.episode.fell)
        )
    kicks = []
    for cid in sorted(stored):
        place = places.get(candidates[cid].genome) if cid in candidates else None
        at = at_speed(verdicts.get(cid, ()), speed)
        if place is not None and at is not None and at.verdict == Verdict.VALIDATED:
            kicks.append(Kick(cid, place, at.predicted_ball_dx))
    return Cell(
        name,
        speed,
        tuple(kicks),
        {k.candidate: candidates[k.candidate].fitness for k in kicks},
        {k.candidate: tuple(stored[k.candidate]) for k in kicks},
    )


def _median(values: Sequence[float | None]) -> float | None:
    """The median, a None (never) counting as more than any number."""
    if not values:
        return None
    middle = statistics.median([float("inf") if v is None else v for v in values])
    return None if middle == float("inf") else middle


def _summary(rows: list[dict[str, Any]], group: Sequence[str]) -> dict[str, Any]:
    plays = sum(r["plays_to_stop"] for r in rows)
    falls = sum(r["falls"] for r in rows)
    return {
        **{k: rows[0][k] for k in group},
        "searches": len(rows),
        "median_plays_to_90": _median([r["plays_to_90"] for r in rows]),
        "reached_90": sum(r["plays_to_90"] is not None for r in rows),
        "median_plays_to_stop": _median([r["plays_to_stop"] for r in rows]),
        "falls": Rate(falls, plays).to_dict(),
        "median_final_over_oracle": _median(
            [r["final_over_oracle"] for r in rows if r["final_over_oracle"] is not None]
        ),
    }


def adaptation(
    runs: RunStore,
    db: Path,
    realities: Sequence[str] | None,
    speeds: Sequence[float] | None,
    repeats: int,
    budget: int,
) -> dict[str, Any]:
    """Every search's row, and the medians per reality, speed and strategy and per
    strategy over all of them."""
    found = cells(runs, db, realities, speeds)
    per_cell, rows = [], []
    for c in (c for c in found if c.kicks):
        for s in Strategy:
            done = [
                {"reality": c.reality, "speed": c.speed, "strategy": s, "repeat": k}
                | outcome(c, search(c, s, k, budget))
                for k in range(repeats)
            ]
            group = ("reality", "speed", "strategy", "oracle_m")
            per_cell.append(_summary(done, group) | {"pool": len(c.kicks)})
            rows += done
    every = [_summary([r for r in rows if r["strategy"] == s], ("strategy",)) for s in Strategy]
    return {
        "rows": rows,
        "summary": {
            "cells": per_cell,
            "strategies": every,
            "empty": [{"reality": c.reality, "speed": c.speed} for c in found if not c.kicks],
            "budget": budget,
            "repeats": repeats,
            "oracle_share": ORACLE_SHARE,
        },
    }


def _value(v: float | int | None, width: int) -> str:
    text = "-" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v)
    return f"{text:>{width}}"


def format_adaptation(result: dict[str, Any]) -> str:
    """Per reality and speed, the medians of each strategy; then each over all."""
    s = result["summary"]
    head = (
        f"  {'strategy':<12}{'to 90%':>8}{'reached':>9}{'to stop':>9}"
        f"{'falls':>12}{'95 %':>13}{'final/oracle':>14}"
    )

    def line(c: dict[str, Any]) -> str:
        f = c["falls"]
        lo, hi = f["ci95"] or (0.0, 0.0)
        return (
            f"  {c['strategy']:<12}{_value(c['median_plays_to_90'], 8)}"
            f"{c['reached_90']:>5}/{c['searches']:<3}{_value(c['median_plays_to_stop'], 9)}"
            f"{f['hits']:>7}/{f['total']:<4}{f'[{lo:.0%}, {hi:.0%}]':>13}"
            f"{_value(c['median_final_over_oracle'], 14)}"
        )

    lines = [
        f"{s['repeats']} searches per strategy, at most {s['budget']} plays each; medians of "
        f"the plays until the choice reaches {s['oracle_share']:.0%} of the oracle (the best "
        "mean travel in the pool, a fall counting 0), of the plays to the stop rule, and of "
        "the final choice over the oracle; falls with their Wilson 95 % interval"
    ]
    seen = None
    for c in s["cells"]:
        if (c["reality"], c["speed"]) != seen:
            seen = (c["reality"], c["speed"])
            lines += [
                "",
                f"{c['reality']}, speed {speed_text(c['speed'])}: {c['pool']} kicks validated "
                f"and played there, oracle {c['oracle_m']:.2f} m",
                head,
            ]
        lines.append(line(c))
    lines += ["", "over every reality and speed", head, *map(line, s["strategies"])]
    for e in s["empty"]:
        lines.append(
            f"  ({e['reality']}, speed {speed_text(e['speed'])}: no kick validated at that "
            "speed was played there)"
        )
    return "\n".join(lines)
