"""A robot's ledger: every execution it ran (candidate, speed, operator, outcome, tracking
error, peak torso tilt, hottest motor, largest current), its falls per day, and each
joint's cumulative load — what an SPL team keeps by hand about a worn, heating NAO.

It is read from the run store, which keeps every outcome a bridge reports as it arrives
(and asks a bridge that comes up for those it missed), so nothing here depends on a
process staying alive.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

from evolver.gate.tables import GateStore
from models.robot.joints import JOINT_NAMES
from models.vocab import FINAL_EXECUTION_STATES, ExecutionState


def _peak(values: list[float]) -> tuple[str, float] | None:
    """The joint with the largest value, and the value (None: not measured)."""
    if len(values) != len(JOINT_NAMES):
        return None
    i = max(range(len(values)), key=values.__getitem__)
    return JOINT_NAMES[i], float(values[i])


def _day(t: float) -> str:
    return time.strftime("%Y-%m-%d", time.localtime(t))


def ledger(store: GateStore, robot: str) -> dict[str, Any]:
    """The robot's ledger as plain data (what ``dualsim-gate ledger --json`` prints)."""
    entries: list[dict[str, Any]] = []
    load = [0.0] * len(JOINT_NAMES)
    hottest = [0.0] * len(JOINT_NAMES)
    for row in store.robot_executions(robot):
        x, s = row.record, row.record.summary
        temperature, current = _peak(s.peak_temperature), _peak(s.peak_current)
        for i, v in enumerate(s.joint_load[: len(load)]):
            load[i] += v
        for i, v in enumerate(s.peak_temperature[: len(hottest)]):
            hottest[i] = max(hottest[i], v)
        entries.append(
            {
                "execution": x.id,
                "started": x.started,
                "candidate": row.candidate,
                "target": x.target,
                "speed": x.speed,
                "operator": row.operator,
                "outcome": x.state,
                "reason": x.reason,
                "rms_error": s.rms_error,
                "max_tilt_deg": s.max_tilt_deg,
                "hottest_joint": None if temperature is None else temperature[0],
                "peak_temperature": None if temperature is None else temperature[1],
                "peak_current_joint": None if current is None else current[0],
                "peak_current": None if current is None else current[1],
            }
        )
    falls = Counter(_day(e["started"]) for e in entries if e["outcome"] == ExecutionState.FELL)
    return {
        "robot": robot,
        "executions": entries,
        "outcomes": dict(Counter(e["outcome"] for e in entries)),
        "falls_per_day": dict(sorted(falls.items())),
        "joint_load": dict(zip(JOINT_NAMES, load, strict=True)),
        "peak_temperature": {n: t for n, t in zip(JOINT_NAMES, hottest, strict=True) if t},
    }


def format_ledger(result: dict[str, Any]) -> str:
    """The ledger for a terminal: the executions, then the falls and the joints' load."""
    robot, entries = result["robot"], result["executions"]
    if not entries:
        return f"{robot}: no executions stored"
    done = sum(n for state, n in result["outcomes"].items() if state in FINAL_EXECUTION_STATES)
    counts = ", ".join(f"{n} {state}" for state, n in sorted(result["outcomes"].items()))
    noun = "execution" if len(entries) == 1 else "executions"
    lines = [f"{robot}: {len(entries)} {noun} ({done} ended: {counts})", ""]
    lines.append(
        f"  {'started':<19} {'candidate':<16} {'speed':>5}  {'operator':<12} {'outcome':<12}"
        f"{'rms err':>8} {'tilt':>6}  hottest motor         largest current"
    )
    for e in entries:
        hot = f"{e['hottest_joint']} {e['peak_temperature']:.0f} C" if e["hottest_joint"] else "-"
        amps = (
            f"{e['peak_current_joint']} {e['peak_current']:.2f} A"
            if e["peak_current_joint"]
            else "-"
        )
        started = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(e["started"]))
        lines.append(
            f"  {started:<19} {e['candidate']:<16} {e['speed']:>5g}  {e['operator'] or '-':<12} "
            f"{e['outcome']:<12}{e['rms_error']:>8.3f} {e['max_tilt_deg']:>5.0f}°  {hot:<21} {amps}"
        )
    lines += [
        "",
        "falls per day: "
        + (", ".join(f"{d} {n}" for d, n in result["falls_per_day"].items()) or "none"),
    ]
    worked = sorted(result["joint_load"].items(), key=lambda kv: kv[1], reverse=True)
    lines.append(
        "cumulative joint load (A s, the motor current's integral), most worked first: "
        + ", ".join(f"{n} {v:.1f}" for n, v in worked[:6] if v > 0)
    )
    return "\n".join(lines)
