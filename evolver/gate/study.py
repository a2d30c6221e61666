"""The paper's validation table, in silico: every candidate of a run, whatever its
verdict, played once on each reality profile (one built on each engine family), and
the gate's verdict set against what "reality" did."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from evolver.gate.service import Gate
from evolver.pool.scheduler import WorkerPool
from models.task.episode import Episode
from models.task.reality import reality
from models.wire.evaluation import EvalItem

#: An effective kick on "reality": no fall and the ball at least this far forward (m).
KICK_M = 0.1
OUTCOMES = ("transferred", "no kick", "fell")
GROUPS = ("validated", "marginal", "unstable")


def outcome(e: Episode) -> str:
    if e.fell:
        return "fell"
    return "transferred" if e.ball_dx >= KICK_M else "no kick"


@dataclass(frozen=True)
class Rate:
    hits: int
    total: int

    @property
    def rate(self) -> float | None:
        return self.hits / self.total if self.total else None

    def text(self) -> str:
        return f"{self.hits}/{self.total}" + (f" = {self.rate:.0%}" if self.total else "")


def run_study(gate: Gate, pools: dict[str, WorkerPool], families: list[str], seed: int = 0) -> None:
    """Play every candidate on each family's reality and store the episodes."""
    candidates = gate.candidates.all()
    episode_s = gate.config.sim_settings().episode_s
    for family in families:
        r = reality(family, seed)
        items = [EvalItem(i, motion=gate.motion_of(c.genome)) for i, c in enumerate(candidates)]
        results = pools[family].evaluate(items, r.settings.with_(episode_s=episode_s), r.scenario)
        for i, c in enumerate(candidates):
            gate.candidates.put_study(c.id, r.name, results[i][0])


def study_table(gate: Gate) -> dict[str, Any]:
    """Counts of reality outcome per verdict and the transfer rates, per reality."""
    verdicts = {c.id: c.verdict for c in gate.candidates.all()}
    by_reality: dict[str, list[tuple[str | None, Episode]]] = {}
    for cid, name, episode in gate.candidates.studies():
        by_reality.setdefault(name, []).append((verdicts.get(cid), episode))
    out: dict[str, Any] = {}
    for name, rows in sorted(by_reality.items()):
        table = {g: dict.fromkeys(OUTCOMES, 0) for g in GROUPS}
        pending = 0
        for verdict, episode in rows:
            if verdict in table:
                table[verdict][outcome(episode)] += 1
            else:
                pending += 1
        passed = Rate(table["validated"]["transferred"], sum(table["validated"].values()))
        refused = Rate(
            sum(table[g]["transferred"] for g in ("marginal", "unstable")),
            sum(sum(table[g].values()) for g in ("marginal", "unstable")),
        )
        out[name] = {
            "table": table,
            "not_yet_judged": pending,
            "validated_transfer": [passed.hits, passed.total],
            "rejected_transfer": [refused.hits, refused.total],
            "validated_rate": passed.rate,
            "rejected_rate": refused.rate,
            "summary": (
                f"validated transfer {passed.text()}, gate-rejected transfer {refused.text()}"
            ),
        }
    return out


def format_table(result: dict[str, Any]) -> str:
    lines = []
    for name, r in result.items():
        lines.append(f"{name}: an effective kick = no fall and the ball >= {KICK_M} m forward")
        lines.append(f"  {'verdict':<10}" + "".join(f"{o:>13}" for o in OUTCOMES) + f"{'total':>8}")
        for g in GROUPS:
            row = r["table"][g]
            lines.append(
                f"  {g:<10}"
                + "".join(f"{row[o]:>13}" for o in OUTCOMES)
                + f"{sum(row.values()):>8}"
            )
        lines.append(f"  {r['summary']}")
        if r["not_yet_judged"]:
            lines.append(f"  ({r['not_yet_judged']} candidates not yet validated are left out)")
    return "\n".join(lines)
