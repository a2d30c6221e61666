"""Exact replays: an evaluation is a pure function of (motion, scenario, settings).

Many varied motions — random genomes across the restriction range, held poses, a topple,
the sample kick, evolved kickers — played one after another in one world, in two orders,
must give bit for bit what a freshly loaded world gives each of them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from models.motion import genome
from models.motion.keyframes import Motion, sample_kick
from models.robot.joints import STAND_INIT, posture
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.vocab import ENGINES
from sims.task.evaluator import make_engine
from sims.task.kick import run_episode

pytestmark = pytest.mark.world

DATA = Path(__file__).parents[1] / "data"


def varied_motions(n_random: int = 48) -> list[Motion]:
    """Random genomes with each keyframe's restriction gene set across 0..15 (wide,
    thrashing motions to nearly still ones), and motions known to stand, fall and kick."""
    rng = np.random.default_rng(2026)
    motions = [Motion(np.tile(STAND_INIT, (4, 1)), np.ones(4)), sample_kick()]
    motions.append(Motion(np.tile(posture("StandZero"), (4, 1)), np.full(4, 0.3)))
    for k in range(n_random):
        bits = rng.integers(0, 2, genome.N_BITS)
        hexed = list(genome.to_hex(bits))
        for r in range(4):  # genes 96..99: the restriction of each keyframe
            hexed[96 + r] = "0123456789abcdef"[(k + 5 * r) % 16]
        motions.append(genome.decode(genome.from_hex("".join(hexed))))
    evolved = DATA / "evolved_motions.json"
    if evolved.exists():
        motions += [genome.decode(genome.from_hex(h)) for h in json.loads(evolved.read_text())]
    return motions


def record(e: Episode) -> dict:
    d = e.to_dict()
    d.pop("wall_s")  # the only field that is not physics
    return d


SCENARIO = Scenario(
    friction=0.9, mass_scale=1.02, mass_jitter=0.03, ball_offset=(0.005, -0.004), latency=0.01
)


@pytest.mark.slow
@pytest.mark.parametrize("name", ENGINES)
def test_one_world_in_any_order_replays_a_fresh_world_bit_for_bit(name):
    motions = varied_motions()
    fresh = []
    for m in motions:
        engine = make_engine(name)
        try:
            fresh.append(record(run_episode(engine, m, SCENARIO)))
        finally:
            engine.close()
    kinds = {
        "fell": sum(f["fell"] for f in fresh),
        "kicked": sum(f["ball_dx"] > 0.05 for f in fresh),
    }
    assert len(motions) >= 50 and kinds["fell"] >= 10 and kinds["kicked"] >= 5, kinds
    engine = make_engine(name)
    try:
        forward = [record(run_episode(engine, m, SCENARIO)) for m in motions]
        for m in motions[:5]:  # other scenarios in between leave nothing behind either
            run_episode(engine, m, Scenario(friction=1.2, mass_scale=0.9))
        backward = [record(run_episode(engine, m, SCENARIO)) for m in reversed(motions)][::-1]
    finally:
        engine.close()
    differ = [
        i
        for i, (f, a, b) in enumerate(zip(fresh, forward, backward, strict=True))
        if not f == a == b
    ]
    assert differ == [], f"{len(differ)} of {len(motions)} differ from a fresh world: {differ}"
