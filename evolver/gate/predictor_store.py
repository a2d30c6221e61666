"""The transfer predictor's models in the run store, versioned: each fit is kept with
what it was trained on (rows, stores, realities, candidates) and its cross-validated
figures, as JSON (a model is a few numbers; no pickle, so a store never runs code).
Its own table, created here: the gate's tables do not depend on it. The gate reads the
latest model to apply it; ``dualsim-lab predictor`` (:mod:`lab.training`) fits and puts
one."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from evolver.gate.features import FEATURES, candidate_features, samples
from evolver.gate.predictor_model import Model, outcome_shift, shifted
from evolver.gate.tables import GateStore
from evolver.store import RunStore

SCHEMA = """
CREATE TABLE IF NOT EXISTS predictor_models (
    version INTEGER PRIMARY KEY AUTOINCREMENT, created REAL NOT NULL,
    feature_names TEXT NOT NULL, model TEXT NOT NULL, trained_on TEXT NOT NULL,
    metrics TEXT NOT NULL)
"""


@dataclass(frozen=True)
class StoredModel:
    version: int
    created: float
    model: Model
    trained_on: dict[str, Any]
    metrics: dict[str, Any]


class ModelStore:
    def __init__(self, store: RunStore) -> None:
        self.store = store
        with store.snapshot() as db:  # a write only if the table is not there yet
            db.execute(SCHEMA)

    def put(self, model: Model, trained_on: dict[str, Any], metrics: dict[str, Any]) -> int:
        """Store a new version; returns its number."""
        with self.store.transaction() as db:
            cur = db.execute(
                "INSERT INTO predictor_models (created, feature_names, model, trained_on, metrics)"
                " VALUES (?,?,?,?,?)",
                (
                    time.time(),
                    json.dumps(list(model.feature_names)),
                    json.dumps(model.to_dict()),
                    json.dumps(trained_on),
                    json.dumps(metrics),
                ),
            )
            return int(cur.lastrowid or 0)

    def latest(self) -> StoredModel | None:
        with self.store.snapshot() as db:
            row = db.execute(
                "SELECT version, created, model, trained_on, metrics FROM predictor_models"
                " ORDER BY version DESC LIMIT 1"
            ).fetchone()
        if row is None:
            return None
        v, created, model, trained_on, metrics = row
        return StoredModel(
            v,
            created,
            Model.from_dict(json.loads(model)),
            json.loads(trained_on),
            json.loads(metrics),
        )


@dataclass(frozen=True)
class Predicted:
    """The latest model's P(transfer) per (candidate, judged speed); on a robot, shifted
    by the logit its own outcomes (executions, and study plays of a reality of that name)
    gave."""

    version: int
    p: dict[tuple[str, float], float]
    robot_shift: float = 0.0
    robot_outcomes: int = 0


def predictions(store: GateStore, robot: str = "") -> Predicted | None:
    """None when the store holds no model, or only one fitted on other features (fit it
    again)."""
    stored = ModelStore(store.store).latest()
    if stored is None or stored.model.feature_names != FEATURES:
        return None
    rows = candidate_features(store)
    shift, n = 0.0, 0
    if robot:
        own = samples(store, "", robot, rows)
        shift, n = outcome_shift(stored.model, own), len(own)
    keys = list(rows)
    if not keys:
        return Predicted(stored.version, {}, shift, n)
    p = shifted(stored.model.probability(np.array([rows[k][0] for k in keys])), shift)
    return Predicted(stored.version, {k: float(q) for k, q in zip(keys, p, strict=True)}, shift, n)
