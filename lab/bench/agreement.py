"""``dualsim-lab bench agreement``: do the two engines model the same robot? The agreement
battery, printed as a table.

Reference motions — StandInit held, a slow squat, the weight onto one leg and the other
foot lifted and held, the sample kick — and 20 motions evolved in a stored run
(``tests/data/evolved_motions.json``, or ``--evolved FILE`` for another run's), each played in
PyBullet and in MuJoCo at speeds 0.25, 0.5 and 1 (the whole motion, slowed, then the
settle; :mod:`models.motion.speed`). Per motion and speed: whether each engine fell, the
RMS difference of the torso tilt (deg) and of the centre-of-mass path (mm) over the time
both stood, how often the feet's ground contacts agree, and the ball's travel in each.
Quasi-static motions must agree closely; where the engines' own numerics differ (contacts,
solvers) dynamic ones may not, and that is what the validator is there to catch.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.errors import InputError
from models.files import read_json
from models.motion import genome
from models.motion.keyframes import Motion, sample_kick
from models.motion.speed import SETTLE_S, Playback
from models.robot.joints import JOINT_NAMES, STAND_INIT, couple
from models.task.scenario import Scenario
from models.vocab import Engine
from runtime.cli import renamed, run_command
from sims.engines.base import Engine as SimEngine
from sims.task.evaluator import make_engine
from sims.task.kick import Trace, run_episode

SPEEDS = (0.25, 0.5, 1.0)
#: The evolved motions the project keeps as test data (genomes, default coding).
EVOLVED = Path(__file__).parents[2] / "tests" / "data" / "evolved_motions.json"
_J = {n: i for i, n in enumerate(JOINT_NAMES)}


def _pose(**angles: float) -> np.ndarray:
    q = STAND_INIT.copy()
    for name, value in angles.items():
        q[_J[name]] = value
    return couple(q)


def reference_motions() -> dict[str, Motion]:
    """Motions whose physics is mostly quasi-static, and the sample kick."""
    squat = _pose(
        LHipPitch=-0.9, RHipPitch=-0.9, LKneePitch=1.8, RKneePitch=1.8,
        LAnklePitch=-0.95, RAnklePitch=-0.95,
    )  # fmt: skip
    lean = {"LHipRoll": -0.26, "RHipRoll": -0.26, "LAnkleRoll": 0.26, "RAnkleRoll": 0.26}
    lifted = _pose(**lean, RHipPitch=-0.8, RKneePitch=1.3, RAnklePitch=-0.55)
    return {
        "StandInit held": Motion(np.tile(STAND_INIT, (4, 1)), np.ones(4)),
        "slow squat": Motion(np.array([squat, STAND_INIT, squat, STAND_INIT]), np.full(4, 1.5)),
        "one leg, held": Motion(
            np.array([_pose(**lean), lifted, lifted, lifted]), np.array([1.5, 1.0, 1.0, 1.5])
        ),
        "sample kick": sample_kick(),
    }


def evolved_motions(path: Path = EVOLVED) -> dict[str, Motion]:
    if not path.exists():
        return {}
    hexes = read_json(path)
    if not isinstance(hexes, list) or not all(isinstance(h, str) for h in hexes):
        raise InputError(f"{path}: must be a JSON list of genomes (hex strings)")
    return {f"evolved {i + 1:02d}": genome.decode(genome.from_hex(h)) for i, h in enumerate(hexes)}


@dataclass(frozen=True)
class Row:
    motion: str
    speed: float
    fell: tuple[bool, bool]
    tilt_rms_deg: float
    com_rms_mm: float
    contacts_agree: float
    ball_dx: tuple[float, float]
    fitness: tuple[float, float]

    @property
    def falls_agree(self) -> bool:
        return self.fell[0] == self.fell[1]


def compare(motion: Motion, speed: float, name: str, engines: Mapping[Engine, SimEngine]) -> Row:
    playback = Playback(5.0, speed, SETTLE_S)
    traces, episodes = [], []
    for engine in engines.values():
        trace = Trace()
        episodes.append(run_episode(engine, motion, Scenario(), playback, trace=trace))
        traces.append(trace)
    n = min(len(t.t) for t in traces)
    a, b = traces
    if n:
        tilt = math.sqrt(float(np.mean((np.array(a.tilt[:n]) - np.array(b.tilt[:n])) ** 2)))
        gap = np.linalg.norm(np.array(a.com[:n]) - np.array(b.com[:n]), axis=1)
        com = 1000 * math.sqrt(float(np.mean(gap**2)))
        contacts = float(np.mean(np.all(np.array(a.feet[:n]) == np.array(b.feet[:n]), axis=1)))
    else:
        tilt = com = math.nan
        contacts = math.nan
    return Row(
        name,
        speed,
        (episodes[0].fell, episodes[1].fell),
        tilt,
        com,
        contacts,
        (episodes[0].ball_dx, episodes[1].ball_dx),
        (episodes[0].fitness, episodes[1].fitness),
    )


def battery(motions: dict[str, Motion], speeds: tuple[float, ...] = SPEEDS) -> list[Row]:
    engines = {name: make_engine(name) for name in Engine}
    try:
        return [compare(m, s, name, engines) for name, m in motions.items() for s in speeds]
    finally:
        for engine in engines.values():
            engine.close()


def table(rows: list[Row]) -> str:
    head = (
        f"{'motion':<16} {'speed':>5}  {'fell b/m':>8}  {'tilt rms':>8}  {'CoM rms':>8}"
        f"  {'contacts':>8}  {'ball b / m (m)':>15}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        fell = "/".join("F" if f else "-" for f in r.fell)
        lines.append(
            f"{r.motion:<16} {r.speed:>5.2f}  {fell:>8}  {r.tilt_rms_deg:>6.2f} °"
            f"  {r.com_rms_mm:>5.1f} mm  {100 * r.contacts_agree:>7.1f}%"
            f"  {r.ball_dx[0]:>6.2f} / {r.ball_dx[1]:<6.2f}"
        )
    return "\n".join(lines)


def summary(rows: list[Row]) -> str:
    """One line per kind of motion (reference, evolved) and speed."""
    out = []
    for label, evolved in (("reference", False), ("evolved", True)):
        for speed in sorted({r.speed for r in rows}):
            subset = [
                r for r in rows if r.motion.startswith("evolved") == evolved and r.speed == speed
            ]
            if subset:
                out.append(f"{label:<9} at {speed:4.2f}: {_line(subset)}")
    return "\n".join(out)


def _line(rows: list[Row]) -> str:
    only_b = sum(r.fell == (True, False) for r in rows)
    only_m = sum(r.fell == (False, True) for r in rows)
    both = sum(r.fell == (True, True) for r in rows)
    fb, fm = np.array([r.fitness for r in rows]).T
    corr = float(np.corrcoef(fb, fm)[0, 1]) if len(rows) > 2 and fb.std() and fm.std() else 0
    return (
        f"falls agree {sum(r.falls_agree for r in rows)}/{len(rows)} (PyBullet only {only_b},"
        f" MuJoCo only {only_m}, both {both}); tilt RMS median "
        f"{np.nanmedian([r.tilt_rms_deg for r in rows]):.2f} deg, CoM RMS median "
        f"{np.nanmedian([r.com_rms_mm for r in rows]):.1f} mm, contacts agree "
        f"{100 * np.nanmin([r.contacts_agree for r in rows]):.0f}-"
        f"{100 * np.nanmax([r.contacts_agree for r in rows]):.0f} %; fitness r {corr:.2f}"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualsim-lab bench agreement",
        description=__doc__,
    )
    parser.add_argument(
        "--evolved",
        type=Path,
        default=EVOLVED,
        metavar="FILE",
        help="the evolved genomes (a JSON list of hex) to play (default: the test data's)",
    )
    parser.add_argument(
        "--speed",
        type=float,
        action="append",
        metavar="S",
        help=f"a speed to play at (repeatable; default {', '.join(map(str, SPEEDS))})",
    )
    renamed(parser, "--speeds", "--speed, repeated (--speed 0.25 --speed 0.5)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_command(parser.prog, lambda: run(args))


def run(args: argparse.Namespace) -> int:
    speeds = tuple(args.speed or SPEEDS)
    for speed in speeds:
        if not 0.0 < speed <= 1.0:
            raise InputError(f"--speed: {speed} is not in (0, 1]")
    motions = reference_motions() | evolved_motions(args.evolved)
    rows = battery(motions, speeds)
    print(table(rows))
    print(summary(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
