"""How much a robot's own outcomes help: the cross-validation of the predictor shifted by
a few outcomes of a reality it was not trained on (the shift itself, which the gate
applies when it lists for a robot, is :func:`evolver.gate.predictor_model.shift`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from evolver.gate.features import Sample
from evolver.gate.predictor_model import matrix, outcome_shift, shifted
from lab.predictor import fit, pooled

#: Outcomes revealed per held-out reality in the cross-validation: a morning's work.
REVEALED = 10


def by_reality_after(
    samples: Sequence[Sample], revealed: int = REVEALED, seed: int = 0
) -> dict[str, Any]:
    """Each reality held out in turn, the model trained on the others, then ``revealed``
    of its own outcomes (drawn at random, seeded) shift it; judged on the rest of that
    reality's outcomes."""
    groups = sorted({s.reality for s in samples})
    rng = np.random.default_rng(seed)
    p: list[float] = []
    cut: list[float] = []
    held: list[Sample] = []
    for g in groups:
        train = [s for s in samples if s.reality != g]
        own = [s for s in samples if s.reality == g]
        if not train or len(own) <= revealed:
            continue
        order = rng.permutation(len(own))
        seen = [own[i] for i in order[:revealed]]
        rest = [own[i] for i in order[revealed:]]
        model = fit(train)
        q = shifted(model.probability(matrix(rest)[0]), outcome_shift(model, seen))
        p += q.tolist()
        cut += [model.threshold] * len(rest)
        held += rest
    return pooled(p, cut, held) | {"groups": groups, "revealed": revealed}
