"""What no gate could beat on a study: each candidate's own transfer rate over the
realities, sorted, says how many candidates a gate that knew every outcome in advance
could validate at a transfer rate of at least 90 %, and how often the rest would still
transfer. It tells whether the gate or the candidates limit the study's figures; it is
a diagnosis from the realities' outcomes, which the gate itself never reads."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from models.vocab import KickOutcome

#: The validated transfer rate the ceiling is reported for (the issue's must-reach).
TARGET = 0.9


def candidate_rates(
    plays: Iterable[tuple[str, float, str]],
) -> dict[float, dict[str, tuple[int, int]]]:
    """Per speed, each candidate's (transferred, played) from its (candidate, speed,
    outcome) plays over the realities."""
    out: dict[float, dict[str, tuple[int, int]]] = {}
    for candidate, speed, result in plays:
        h, n = out.setdefault(speed, {}).get(candidate, (0, 0))
        out[speed][candidate] = (h + (result == KickOutcome.TRANSFERRED), n + 1)
    return out


def ceiling(rates: dict[str, tuple[int, int]]) -> dict[str, Any]:
    """The most candidates an all-knowing gate could validate at >= TARGET transfer, and
    the transfer rate of the ones it would then reject. A set reaches TARGET when its
    surplus, the sum of ``hits - TARGET * plays``, is not negative, so the largest such
    set is the longest run of candidates by falling surplus with a sum >= 0 (in tenths,
    exact for TARGET = 0.9)."""
    tenths = round(TARGET * 10)
    ranked = sorted(rates.values(), key=lambda hn: 10 * hn[0] - tenths * hn[1], reverse=True)
    best: dict[str, Any] = {"candidates": len(ranked), "validated": 0}
    surplus = 0
    for k, (h, n) in enumerate(ranked, start=1):
        surplus += 10 * h - tenths * n
        if surplus >= 0:
            top, rest = ranked[:k], ranked[k:]
            rest_n = sum(n for _, n in rest)
            best = {
                "candidates": len(ranked),
                "validated": k,
                "validated_rate": sum(h for h, _ in top) / sum(n for _, n in top),
                "rejected_rate": sum(h for h, _ in rest) / rest_n if rest_n else None,
            }
    return best


def ceilings(plays: Iterable[tuple[str, float, str]]) -> list[dict[str, Any]]:
    return [{"speed": s, **ceiling(r)} for s, r in sorted(candidate_rates(plays).items())]


def ceiling_text(c: dict[str, Any]) -> str:
    if not c["validated"]:
        return f"no set of its {c['candidates']} candidates transfers {TARGET:.0%} of the time"
    rest = c["rejected_rate"]
    rest_text = (
        "none left"
        if rest is None
        else f"the other {c['candidates'] - c['validated']} transfer {rest:.0%}"
    )
    return (
        f"at most {c['validated']} of {c['candidates']} candidates "
        f"({c['validated'] / c['candidates']:.0%}) transfer {c['validated_rate']:.0%}; {rest_text}"
    )
