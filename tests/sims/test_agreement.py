"""The agreement battery with loose bounds: the two engines model the same robot.

Quasi-static motions must agree closely at every speed; on the evolved motions kept as
test data, played as evolution plays them (full speed, T = 5 s), what stands in PyBullet
must mostly stand in MuJoCo and the fitnesses must go together — yet not be identical:
the engines' own numerics still differ.
"""

from __future__ import annotations

import numpy as np
import pytest

from lab.bench.agreement import battery, evolved_motions, reference_motions
from models.task.scenario import Scenario
from sims.task.evaluator import Evaluator

pytestmark = pytest.mark.world


@pytest.mark.slow
def test_reference_motions_agree_closely_at_every_speed():
    rows = battery(reference_motions())
    for r in rows:
        where = f"{r.motion} at {r.speed}"
        assert r.fell == (False, False), where
        if r.motion == "sample kick":
            assert r.tilt_rms_deg < 6 and r.ball_dx[0] > 0.1 and r.ball_dx[1] > 0.05, where
            continue
        assert r.tilt_rms_deg < 1.0, where
        assert r.com_rms_mm < 5.0, where
        assert r.contacts_agree > 0.9, where


@pytest.mark.slow
def test_evolved_motions_stand_in_both_engines_and_their_fitnesses_go_together():
    motions = list(evolved_motions().values())
    assert len(motions) == 20
    with Evaluator("bullet") as b, Evaluator("mujoco") as m:
        pairs = [(b.evaluate(x, Scenario()), m.evaluate(x, Scenario())) for x in motions]
    standers = [(eb, em) for eb, em in pairs if not eb.fell]
    assert len(standers) >= 10
    assert sum(not em.fell for _, em in standers) >= 0.7 * len(standers)
    fb, fm = np.array([[eb.fitness, em.fitness] for eb, em in pairs]).T
    assert np.corrcoef(fb, fm)[0, 1] >= 0.7
    assert np.abs(fb - fm).max() > 1.0  # two engines, not one engine twice
