"""The paper's validation table, in silico, as evidence: every candidate of a run,
whatever its verdicts, played on every reality profile at every speed, ``repeats``
seeded times each, and the gate's verdict at that speed set against what "reality" did
(docs/reference/gate.md, "What transferred means": transferred = no fall and at least
half the ball travel the gate's engine predicted at that speed)."""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from evolver.gate.features import samples
from evolver.gate.service import Gate
from evolver.gate.tables import GateStore, StudyRow
from evolver.pool.scheduler import Batch, WorkerPool
from lab.ceiling import ceiling_text, ceilings
from lab.predictor import by_reality, figures_text
from models.gate.rules import MIN_KICK_M, TRANSFER_SHARE, outcome
from models.gate.speeds import SpeedVerdict, speed_text
from models.task.reality import Reality
from models.vocab import KICK_OUTCOMES, KickOutcome, Verdict
from models.wire.evaluation import EvalItem

GROUPS = (Verdict.VALIDATED, Verdict.MARGINAL, Verdict.UNSTABLE)


def wilson(hits: int, total: int, z: float = 1.96) -> tuple[float, float] | None:
    """Wilson's 95 % score interval for a rate (sound at small counts and at 0 or 1)."""
    if total == 0:
        return None
    p = hits / total
    centre = (p + z * z / (2 * total)) / (1 + z * z / total)
    half = z * math.sqrt(p * (1 - p) / total + z * z / (4 * total * total)) / (1 + z * z / total)
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Rate:
    hits: int
    total: int

    @property
    def rate(self) -> float | None:
        return self.hits / self.total if self.total else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "hits": self.hits,
            "total": self.total,
            "rate": self.rate,
            "ci95": wilson(*self.pair),
        }

    @property
    def pair(self) -> tuple[int, int]:
        return self.hits, self.total

    def text(self) -> str:
        if not self.total:
            return "0/0"
        lo, hi = wilson(self.hits, self.total) or (0.0, 0.0)
        return f"{self.hits}/{self.total} = {self.rate:.0%} [{lo:.0%}, {hi:.0%}]"


def play(
    gate: Gate,
    pools: dict[str, WorkerPool],
    realities: Sequence[Reality],
    speeds: Sequence[float],
    repeats: int,
    progress: Callable[[int, int], None] | None = None,
    keep: Callable[[list[StudyRow]], None] | None = None,
    skip: Collection[tuple[str, str, float]] = (),
    only: Collection[str] = (),
) -> list[StudyRow]:
    """Every candidate (or those in ``only``) on each reality at each speed, ``repeats``
    times (the reality's seed, then the next ones: other mass draws), with the gate's
    episode and settle, but for the (candidate, reality, speed) in ``skip``. ``keep``
    takes each reality's rows as soon as they are played."""
    candidates = [c for c in gate.candidates.all() if not only or c.id in only]
    motions = {c.id: gate.motion_of(c.genome) for c in candidates}
    episode_s = gate.config.sim_settings().episode_s
    settle = gate.config.gate.settle_s
    todo = {
        r.name: [(c, s) for c in candidates for s in speeds if (c.id, r.name, s) not in skip]
        for r in realities
    }
    total, done = sum(map(len, todo.values())) * repeats, 0
    rows: list[StudyRow] = []
    for r in realities:
        plan = [(c, s, k) for c, s in todo[r.name] for k in range(repeats)]
        if not plan:
            continue
        items = [
            EvalItem(
                n,
                motion=motions[c.id],
                scenario=r.with_seed(r.scenario.seed + k).scenario,
                speed=s,
                settle_s=settle,
            )
            for n, (c, s, k) in enumerate(plan)
        ]

        def tick(batch: Batch) -> None:
            nonlocal done
            done += len(batch.episodes)
            if progress is not None:
                progress(done, total)

        settings = r.settings.with_(episode_s=episode_s)
        results = pools[r.engine].evaluate(items, settings, r.scenario, 1, tick)
        played = [StudyRow(c.id, r.name, s, k, results[n][0]) for n, (c, s, k) in enumerate(plan)]
        if keep is not None:
            keep(played)
        rows += played
    return rows


@dataclass(frozen=True)
class Play:
    """One study play set against the gate's verdict at its speed."""

    candidate: str
    reality: str
    speed: float
    verdict: str
    outcome: str
    #: How far forward the ball went (m).
    ball_dx: float


def judge(store: GateStore, rows: Iterable[StudyRow]) -> tuple[list[Play], int]:
    """Each play with the gate's verdict at its speed and its outcome, and how many had
    no verdict to set against (a speed the gate did not judge, a candidate not judged)."""
    verdicts: dict[tuple[str, float], SpeedVerdict] = {}
    for c in store.all():
        for v in store.speeds(c.id):
            verdicts[(c.id, v.speed)] = v
    plays, unjudged = [], 0
    for row in rows:
        judged = verdicts.get((row.candidate, row.speed))
        if judged is None:
            unjudged += 1
            continue
        o = outcome(row.episode, judged.predicted_ball_dx)
        verdict = str(judged.verdict)
        plays.append(Play(row.candidate, row.reality, row.speed, verdict, o, row.episode.ball_dx))
    return plays, unjudged


def judged_plays(
    store: GateStore, only: Collection[tuple[str, float]] | None = None
) -> tuple[list[Play], int]:
    """:func:`judge` of the stored plays; ``only``: the (reality, speed) pairs to take
    (default: every stored one)."""
    rows = store.studies()
    return judge(store, (r for r in rows if only is None or (r.reality, r.speed) in only))


def study_rows(plays: list[Play]) -> list[dict[str, Any]]:
    """Counts per (reality, speed, verdict at that speed) of each outcome."""
    counts: dict[tuple[str, float, str], dict[str, int]] = {}
    for p in plays:
        cell = counts.setdefault((p.reality, p.speed, p.verdict), dict.fromkeys(KICK_OUTCOMES, 0))
        cell[p.outcome] += 1
    return [
        {"reality": r, "speed": s, "verdict": g, **cell}
        for (r, s, g), cell in sorted(
            counts.items(), key=lambda kv: (kv[0][0], kv[0][1], GROUPS.index(Verdict(kv[0][2])))
        )
    ]


def _rates(rows: list[dict[str, Any]]) -> dict[str, Any]:
    def rate(groups: tuple[str, ...]) -> Rate:
        picked = [r for r in rows if r["verdict"] in groups]
        return Rate(
            sum(r[KickOutcome.TRANSFERRED] for r in picked),
            sum(sum(r[o] for o in KICK_OUTCOMES) for r in picked),
        )

    passed = rate((Verdict.VALIDATED,))
    refused = rate((Verdict.MARGINAL, Verdict.UNSTABLE))
    lift = passed.rate / refused.rate if passed.rate is not None and refused.rate else None
    return {"validated": passed.to_dict(), "rejected": refused.to_dict(), "lift": lift}


def _cell(row: dict[str, Any]) -> tuple[str, float]:
    return row["reality"], row["speed"]


def study_table(
    store: GateStore, only: Collection[tuple[str, float]] | None = None
) -> dict[str, Any]:
    """The study as evidence: the rows, the transfer rates with Wilson intervals and the
    lift per reality and speed, pooled per speed over the realities, and over all; and
    the transfer predictor cross-validated by reality on every stored outcome (the more
    realities it learns from, the better it is judged). ``only``: the (reality, speed)
    pairs to report (default: every stored one)."""
    plays, unjudged = judged_plays(store, only)
    rows = study_rows(plays)
    cells = sorted({_cell(r) for r in rows})
    speeds = sorted({r["speed"] for r in rows})
    return {
        "rows": rows,
        "per_reality": [
            {
                "reality": name,
                "speed": s,
                **_rates([r for r in rows if (r["reality"], r["speed"]) == (name, s)]),
            }
            for name, s in cells
        ],
        "pooled": [{"speed": s, **_rates([r for r in rows if r["speed"] == s])} for s in speeds],
        "all": _rates(rows),
        "ceiling": ceilings([(p.candidate, p.speed, p.outcome) for p in plays]),
        "predictor": by_reality(samples(store, "this run")),
        "unjudged_episodes": unjudged,
        "definition": definition(),
    }


def definition() -> str:
    """What the study counts as a transfer, in words."""
    return (
        f"transferred = no fall and the ball at least {TRANSFER_SHARE:.0%} as far forward "
        f"as the gate's engine predicted at that speed (and at least {MIN_KICK_M * 100:g} cm)"
    )


def _rate_text(r: dict[str, Any]) -> str:
    return Rate(r["hits"], r["total"]).text()


def _lift_text(lift: float | None) -> str:
    return "-" if lift is None else f"{lift:.1f}x"


def format_table(result: dict[str, Any]) -> str:
    """The study for a terminal: the pooled table first, then each reality."""

    def line(name: str, speed: str, cell: dict[str, Any]) -> str:
        return (
            f"  {name:<36}{speed:>6}  {_rate_text(cell['validated']):<28}"
            f"{_rate_text(cell['rejected']):<28}{_lift_text(cell['lift']):>6}"
        )

    head = f"  {'':<36}{'speed':>6}  {'validated transfer':<28}{'rejected transfer':<28}{'lift':>6}"
    lines = [result["definition"], ""]
    lines += ["pooled over the realities (transfer rate, Wilson 95 % interval)", head]
    lines += [line("all realities", speed_text(p["speed"]), p) for p in result["pooled"]]
    lines.append(line("all realities, all speeds", "", result["all"]))
    lines += ["", "what no gate could beat (each candidate's own transfer rate over the realities)"]
    lines += [f"  speed {speed_text(c['speed'])}: {ceiling_text(c)}" for c in result["ceiling"]]
    lines += [
        "",
        "the transfer predictor, each reality held out in turn (dualsim-lab predictor)",
        f"  {figures_text(result['predictor'])}",
    ]
    lines += ["", "per reality", head]
    lines += [line(p["reality"], speed_text(p["speed"]), p) for p in result["per_reality"]]
    lines += ["", "outcomes per reality, speed and verdict"]
    lines.append(
        f"  {'reality':<36}{'speed':>6}  {'verdict':<10}"
        + "".join(f"{o:>12}" for o in KICK_OUTCOMES)
    )
    for r in result["rows"]:
        lines.append(
            f"  {r['reality']:<36}{speed_text(r['speed']):>6}  {r['verdict']:<10}"
            + "".join(f"{r[o]:>12}" for o in KICK_OUTCOMES)
        )
    if result["unjudged_episodes"]:
        lines.append(
            f"  ({result['unjudged_episodes']} episodes at speeds the gate did not judge, or of "
            "candidates not yet validated, are left out)"
        )
    return "\n".join(lines)
