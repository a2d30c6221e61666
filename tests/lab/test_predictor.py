"""The transfer predictor: features from what the gate stored, labels from study plays
and robot executions, cross-validation by reality and by run, the versioned model in
the store, and the CLI (``dualsim-lab predictor`` fits, ``dualsim-gate list`` applies).
Every store is a real SQLite run store in tmp_path, written
through the gate's own store API."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from short_run import SHORT_RUN
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from evolver.gate.cli import main as gate_main
from evolver.gate.features import FEATURES, candidate_features, samples
from evolver.gate.predictor_model import Model, shift, shifted
from evolver.gate.predictor_stage import predictor_verdict
from evolver.gate.predictor_store import ModelStore, predictions
from evolver.gate.tables import GateStore, StudyRow
from evolver.search.evolution import nominal_key
from evolver.store import RunStore
from evolver.store_access import exclusive
from lab.cli import main as lab_main
from lab.predictor import by_reality, by_run, fit, reality_blind_ceiling
from lab.robot_offset import by_reality_after
from lab.study import format_table, study_table
from lab.training import train
from models.errors import InputError
from models.gate.rules import Stage
from models.gate.speeds import SpeedVerdict
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.task.scenario import Scenario
from models.vocab import Verdict
from runtime.zenoh_cli import free_endpoint

BIN = Path(sys.executable).parent
CONFIG = RunConfig(speed=0.5, settle_s=1.0)
SPEEDS = (0.25, 1.0)
REALITIES = tuple(f"reality-{k}" for k in range(6))


def episode(
    ball_dx: float,
    fell: bool = False,
    tilt: float = 12.0,
    fitness: float = 500.0,
    margin: float = 0.05,
    com_x: float = 0.02,
):
    """An episode whose path holds its tilt, centre of mass and (at its middle) margin."""
    path = tuple((tilt, com_x, 0.0, m) for m in (0.07, margin, 0.07))
    return Episode(
        engine="mujoco",
        fitness=fitness,
        upright_time=2.0 if fell else 21.0,
        fell=fell,
        fall_cause="tilt" if fell else "",
        ball_dx=ball_dx,
        ball_dy=0.02,
        max_tilt=tilt,
        steps=4200,
        wall_s=0.1,
        speed=0.25,
        motion_time=5.0,
        path=path,
    )


def build(path: Path, quality: list[float], transfers, seed: int = 0) -> Path:
    """A run store of candidates of the given qualities (0..1): the gate's trials at each
    speed move the ball and tilt the torso by it, and each study play's outcome is
    ``transfers(quality, rng)``: True for a transfer, False for a fall."""
    rng = np.random.default_rng(seed)
    with RunStore(path) as store:
        store.create_run(path.stem, CONFIG.to_file_dict(), "cfg", {}, "set")
        gate = GateStore(store)
        for n, q in enumerate(quality):
            cid, motion = f"c{n:04d}-{path.stem}", f"{n:02x}{path.stem}".ljust(64, "0")
            gate.add(cid, f"{n:04x}{path.stem}", motion, n, 600.0)
            nominal = episode(0.4, fitness=600.0, com_x=0.05)
            store.put_evaluations([(nominal_key(CONFIG, motion), None, nominal, "w")])
            for speed in (*SPEEDS, 0.5):
                trials = [episode(0.3)] + [
                    episode(
                        0.3 * (0.2 + q) * rng.uniform(0.8, 1.2),
                        tilt=40 - 30 * q,
                        margin=0.06 * q - 0.02 + rng.normal(0.0, 0.005),
                    )
                    for _ in range(5)
                ]
                gate.put_trials(
                    cid, 0, speed, "mujoco", [(Scenario().to_dict(), e) for e in trials]
                )
                verdict = Verdict.VALIDATED if q > 0.3 else Verdict.MARGINAL
                gate.put_speed(cid, SpeedVerdict(speed, verdict, "", 500.0, 0.3))
            gate.put_study(
                [
                    StudyRow(cid, r, s, k, episode(0.3, False) if won else episode(0.0, True))
                    for r in REALITIES
                    for s in SPEEDS
                    for k in range(2)
                    for won in [transfers(q, rng)]
                ]
            )
    return path


QUALITY = [k / 19 for k in range(20)]


@pytest.fixture
def separable(tmp_path) -> Path:
    return build(tmp_path / "sep.db", QUALITY, lambda q, rng: q > 0.5)


def read(path: Path):
    with RunStore(path) as store:
        return samples(GateStore(store), str(path))


def test_features_come_from_the_gates_trials_and_the_primarys_own_play(separable):
    with RunStore(separable) as store:
        rows = candidate_features(GateStore(store))
    assert len(rows) == 20 * 3  # every judged speed, studied or not
    named = dict(zip(FEATURES, rows[("c0019-sep", 0.25)][0], strict=True))
    assert named["speed"] == 0.25 and named["nominal_ball_dx"] == 0.3
    assert named["fall_fraction"] == 0.0 and named["tilt_max_deg"] == 12.0
    # The first stage's unperturbed play at evolution's speed (0.3 m) against the primary's
    # stored nominal play (0.4 m, fitness 600 against 500).
    assert named["engines_ball_ratio"] == pytest.approx(0.75)
    assert named["engines_fitness_ratio"] == pytest.approx(500 / 600)
    # Paths: the nominal trial's closest approach to tipping, the perturbed trials' median
    # of theirs, and the engines' centre-of-mass tracks 3 cm apart with equal tilts.
    assert named["support_margin_nominal"] == 0.05
    assert 0.02 < named["support_margin_median"] < 0.06
    assert named["engines_com_rms"] == pytest.approx(0.03)
    assert named["engines_tilt_rms"] == 0.0


def test_labels_are_the_studys_outcomes_and_the_robots_finished_executions(separable):
    with RunStore(separable) as store:
        gate = GateStore(store)
        for eid, state in (("x1", "transferred"), ("x2", "fell"), ("x3", "aborted")):
            gate.put_execution(eid, "c0019-sep", "nao-7", "nao", 0.25, state, {})
        rows = samples(gate, "sep")
        on_robot = samples(gate, "sep", "nao-7")
        on_reality = samples(gate, "sep", REALITIES[0])
    assert len(rows) == 20 * len(REALITIES) * len(SPEEDS) * 2 + 2
    robot = [s for s in rows if s.reality == "nao-7"]
    assert on_robot == robot and on_reality == [s for s in rows if s.reality == REALITIES[0]]
    assert sorted(s.transferred for s in robot) == [False, True]
    assert all(s.transferred == (int(s.candidate[1:5]) / 19 > 0.5) for s in rows if s not in robot)


def test_the_predictor_learns_a_separable_signal_on_held_out_realities(separable):
    m = by_reality(read(separable))
    assert m["rows"] == 20 * 6 * 2 * 2 and m["groups"] == list(REALITIES)
    assert m["auc"] > 0.95
    assert m["predictor_balanced_accuracy"] > m["rule_balanced_accuracy"]
    assert sum(b["count"] for b in m["calibration"]) == m["rows"]


def test_random_outcomes_give_an_auc_near_one_half(tmp_path):
    path = build(tmp_path / "coin.db", QUALITY, lambda q, rng: bool(rng.random() < 0.5), seed=3)
    m = by_reality(read(path))
    assert m["rows"] == 480
    assert abs(m["auc"] - 0.5) < 0.12
    assert abs(m["predictor_balanced_accuracy"] - 0.5) < 0.12


def test_a_rare_transfer_is_cut_at_the_training_rate_not_at_one_half(tmp_path):
    """Transfers at most 30 % likely: every p stays below 0.5, so a 0.5 cut would call
    nothing a transfer (balanced accuracy 0.5) however well the model ranks."""
    rows = read(build(tmp_path / "rare.db", QUALITY, lambda q, rng: bool(rng.random() < 0.3 * q)))
    model = fit(rows)
    rate = float(np.mean([s.transferred for s in rows]))
    assert model.threshold == pytest.approx(rate) and rate < 0.25
    p = model.probability(np.array([s.features for s in rows]))
    assert p.max() < 0.5
    m = by_reality(rows)
    assert m["auc"] > 0.65 and m["predictor_balanced_accuracy"] > 0.6
    assert Model.from_dict(model.to_dict()) == model
    old = {k: v for k, v in model.to_dict().items() if k != "threshold"}
    assert Model.from_dict(old).threshold == 0.5  # a model stored before the cut was kept


def test_the_ceiling_is_what_a_predictor_blind_to_the_reality_could_reach(separable):
    rows = read(separable)
    assert reality_blind_ceiling(rows) == 1.0  # outcomes set by the candidate alone
    assert by_reality(rows)["auc_ceiling"] == 1.0
    # Outcomes set by the reality alone: every candidate transfers on half the fleet.
    by_place = [replace(s, transferred=s.reality in REALITIES[:3]) for s in rows]
    assert reality_blind_ceiling(by_place) == 0.5
    assert reality_blind_ceiling(by_place[:1]) is None  # one class


def test_by_run_holds_out_candidates_the_training_run_already_has(tmp_path):
    a = build(tmp_path / "a.db", QUALITY, lambda q, rng: q > 0.5)
    b = build(tmp_path / "b.db", QUALITY[::2], lambda q, rng: q > 0.5)
    m = by_run(read(a) + read(b))
    assert m["groups"] == sorted([str(a), str(b)])
    assert m["auc"] > 0.95 and m["rows"] == (20 + 10) * 24
    assert m["left_out_seen_candidates"] == 0  # another run, other motions


def test_one_reality_or_one_class_gives_no_figures_and_says_why(tmp_path):
    rows = read(build(tmp_path / "one.db", QUALITY, lambda q, rng: True))
    assert by_reality(rows)["auc"] is None
    assert "one class" in by_reality(rows)["reason"]
    alone = [s for s in rows if s.reality == REALITIES[0]]
    assert "nothing to hold out" in by_reality(alone)["reason"]


def test_the_model_is_the_standardised_logistic_regression_of_scikit_learn(tmp_path):
    rows = read(build(tmp_path / "coin.db", QUALITY, lambda q, rng: bool(rng.random() < q)))
    x = np.array([s.features for s in rows])
    y = np.array([s.transferred for s in rows])
    reference = make_pipeline(StandardScaler(), LogisticRegression(C=1.0, max_iter=5000))
    np.testing.assert_allclose(
        fit(rows).probability(x), reference.fit(x, y).predict_proba(x)[:, 1], atol=1e-3
    )


def test_the_model_is_versioned_in_the_store_and_predicts_the_same_after(separable):
    with RunStore(separable) as store:
        gate = GateStore(store)
        assert predictions(gate) is None  # no model yet: list shows none
        first, report = train([("sep", gate)])
        second, _ = train([("sep", gate)])
        stored = ModelStore(store).latest()
        predicted = predictions(gate)
    assert predicted is not None
    version, p = predicted.version, predicted.p
    assert (first, second, version) == (1, 2, 2)
    assert stored is not None and stored.version == 2
    assert stored.model.to_dict() == report["model"]
    assert stored.trained_on == report["trained_on"] and stored.trained_on["rows"] == 480
    assert stored.metrics["by_reality"]["auc"] > 0.95
    assert len(p) == 20 * 3 and p[("c0019-sep", 0.25)] > 0.9 > 0.1 > p[("c0000-sep", 0.25)]


def test_the_study_table_carries_the_predictor(separable):
    with RunStore(separable) as store:
        table = study_table(GateStore(store))
    figures = table["predictor"]
    assert {"auc", "predictor_balanced_accuracy", "rule_balanced_accuracy", "rows"} <= set(figures)
    assert figures["rows"] == 480 and figures["auc"] > 0.95
    assert "transfer predictor" in format_table(table)


def gate_cli(*args: str) -> str:
    done = subprocess.run(
        [str(BIN / "dualsim-gate"), *args], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def lab_cli(*args: str) -> str:
    """``dualsim-lab ARGS`` in a process of its own (as a module: the worktree's code)."""
    done = subprocess.run(
        [sys.executable, "-m", "lab.cli", *args], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def listing(capsys, *args: str) -> str:
    capsys.readouterr()
    assert gate_main(["list", *args]) == 0
    return capsys.readouterr().out


@pytest.mark.world
def test_predictor_and_list_from_the_command_line(tmp_path, separable, capsys):
    other = build(tmp_path / "other.db", QUALITY[1::2], lambda q, rng: q > 0.5)
    report = json.loads(
        lab_cli(
            "predictor",
            "--db",
            str(separable),
            "--db",
            str(other),
            "--json",
            "--hold-out",
            REALITIES[0],
        )
    )
    assert report["version"] == 1 and report["trained_on"]["rows"] == 480 + 240
    metrics = report["metrics"]
    assert metrics["by_reality"]["auc"] > 0.95 and metrics["by_run"]["auc"] > 0.95
    assert metrics["held_out_realities"]["rows"] == 120
    few, more = (metrics[f"by_reality_after_{k}robot_outcomes"] for k in ("few_", ""))
    assert (few["revealed"], more["revealed"]) == (5, 10)
    assert few["rows"] - more["rows"] == 5 * len(REALITIES)  # each reality's revealed ones
    # The listing in this process: the same entry point, without another start-up.
    listed = json.loads(listing(capsys, "--db", str(separable), "--json"))
    speeds = listed[-1]["predicted_transfer"]["speeds"]
    assert [s["speed"] for s in speeds] == [0.25, 0.5, 1.0] and speeds[0]["probability"] > 0.9
    assert "; p 0." in listing(capsys, "--db", str(separable))
    assert "predicted_transfer" not in json.loads(listing(capsys, "--db", str(other), "--json"))[0]


def test_the_predictor_refuses_a_store_an_evolver_serves(separable, capsys):
    """The evolver holds the store's owner lock while it serves: it is the store's only
    writer, so fitting a model into that store is refused, and nothing is written."""
    with exclusive(separable):  # what dualsim-evolver run holds from start to end
        assert lab_main(["predictor", "--db", str(separable)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dualsim-lab: error: the predictor is kept in the first store")
    assert "in use by another evolver" in err and "nothing was written" in err
    with RunStore(separable) as store:
        assert ModelStore(store).latest() is None
    # Freed, the same command fits and keeps version 1.
    assert lab_main(["predictor", "--db", str(separable), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["version"] == 1


# --- learning from one robot ------------------------------------------------------------


def test_a_robots_shift_is_what_its_outcomes_say_held_back_by_the_prior():
    p = np.full(1000, 0.5)
    y = np.arange(1000) % 5 == 0  # 20 % transfer where the model says 50 %
    assert shift(p, y) == pytest.approx(math.log(0.2 / 0.8), abs=0.01)  # many: as far as they say
    few = shift(p[:5], y[:5])
    assert math.log(0.2 / 0.8) < few < 0  # five: part of the way
    assert shift(p[:0], y[:0]) == 0.0
    assert shifted(np.array([0.5]), math.log(0.25))[0] == pytest.approx(0.2)


def test_outcomes_that_only_the_reality_decides_are_learnt_from_a_few_of_them(separable):
    with RunStore(separable) as store:
        rows = samples(GateStore(store), "sep")
    # Half the fleet takes everything, the other half nothing: no candidate feature helps.
    by_place = [replace(s, transferred=s.reality in REALITIES[:3]) for s in rows]
    blind = by_reality(by_place)
    after = by_reality_after(by_place, revealed=10)
    assert after["revealed"] == 10 and after["rows"] == len(by_place) - 10 * len(REALITIES)
    assert after["auc_ceiling"] < 0.6 and blind["auc"] < 0.6  # (10 of each reality drawn)
    assert after["auc"] > 0.95 and after["predictor_balanced_accuracy"] > 0.95


@pytest.mark.world
def test_list_for_a_robot_shifts_p_by_its_executions(tmp_path, separable, capsys):
    lab_cli("predictor", "--db", str(separable))
    with RunStore(separable) as store:
        gate = GateStore(store)
        for n in range(6):  # the best candidate falls on this robot every time
            gate.put_execution(f"x{n}", "c0019-sep", "nao-7", "nao", 0.25, "fell", {})
    fleet = json.loads(listing(capsys, "--db", str(separable), "--json"))
    robot = json.loads(listing(capsys, "--db", str(separable), "--json", "--robot", "nao-7"))
    p = [c["predicted_transfer"]["speeds"][0]["probability"] for c in (fleet[-1], robot[-1])]
    assert p[1] < p[0]
    on = robot[-1]["predicted_transfer"]
    assert (on["robot"], on["robot_outcomes"]) == ("nao-7", 6) and on["robot_shift"] < 0
    assert "robot" not in fleet[-1]["predicted_transfer"]
    text = listing(capsys, "--db", str(separable), "--robot", "nao-7")
    assert text.startswith("nao-7: 6 outcomes on it: odds of a transfer 0.")
    assert "no outcomes on it yet" in listing(capsys, "--db", str(separable), "--robot", "nao-8")


# --- the gate's predictor stage ----------------------------------------------------------


def test_a_predictor_stage_follows_the_engines_in_the_run_file():
    stages = [{"engine": "mujoco"}, {"kind": "predictor", "threshold": 0.7}]
    gate = RunConfig.from_dict({"gate": {"stages": stages}}).gate
    assert [s.kind for s in gate.stages] == ["engine", "predictor"]
    assert gate.stages[1].threshold == 0.7 and gate.engines == ("mujoco",)
    again = RunConfig.from_dict(json.loads(json.dumps(RunConfig(gate=gate).to_file_dict())))
    assert again.gate == gate
    for bad, why in (
        ([{"kind": "predictor"}], "the first validation stage must be an engine"),
        ([{}, {"kind": "oracle"}], "gate.stages.kind: 'oracle' is not one of"),
        ([{}, {"kind": "predictor", "threshold": 1.5}], "gate.stages.threshold"),
        ([{}, {"kind": "predictor", "perturb": {"latency": [0, 0.1]}}], "plays nothing"),
    ):
        with pytest.raises(InputError, match=why):
            RunConfig.from_dict({"gate": {"stages": bad}})


def test_the_predictor_stage_passes_what_the_model_trusts_and_says_why(separable):
    stage = Stage(kind="predictor", threshold=0.5)
    with RunStore(separable) as store:
        gate = GateStore(store)
        good, poor = gate.get("c0019-sep"), gate.get("c0000-sep")
        none = predictor_verdict(gate, good, 0.25, stage, "stage 2 (predictor)", 500.0, 0.3)
        train([("sep", gate)])
        passed = predictor_verdict(gate, good, 0.25, stage, "stage 2 (predictor)", 500.0, 0.3)
        refused = predictor_verdict(gate, poor, 0.25, stage, "stage 2 (predictor)", 500.0, 0.3)
    assert none.verdict == Verdict.MARGINAL and "no predictor model in the store" in none.reason
    assert passed.verdict == Verdict.VALIDATED
    assert re.match(r"stage 2 \(predictor\): P\(transfer\) (0\.9\d|1\.00), ", passed.reason)
    assert "at least 0.5 (predictor model v1)" in passed.reason
    assert refused.verdict == Verdict.MARGINAL and "below 0.5" in refused.reason
    assert (passed.reference_fitness, passed.predicted_ball_dx) == (500.0, 0.3)


PREDICTED_RUN = (
    SHORT_RUN
    + """speeds = [0.25]
ramp = []
[[gate.stages]]
engine = "mujoco"
[[gate.stages]]
kind = "predictor"
threshold = 0.5
"""
)


@pytest.mark.timeout(600)
@pytest.mark.slow
def test_a_run_gated_by_the_predictor_waits_for_a_model_and_then_heeds_it(
    tmp_path, zsession, endpoint
):
    """A real run whose chain ends in the predictor: no model, no validated speed; after
    a study and a fitted model, re-validation gives each speed the model's verdict."""
    (tmp_path / "run.toml").write_text(PREDICTED_RUN)
    db = str(tmp_path / "p.db")
    here = ("-e", endpoint)  # the test's session, never a stack that happens to run here
    run = [
        str(BIN / "dualsim-evolver"),
        "run",
        "--db",
        db,
        "--run-file",
        str(tmp_path / "run.toml"),
    ]
    done = subprocess.run(
        [*run, "--local-workers", "2", *here, "-l", free_endpoint()],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    views = json.loads(gate_cli("list", "--db", db, "--json"))
    assert views and all(v["state"] in ("marginal", "unstable") for v in views)
    engine_passed = [v for v in views if "no predictor model in the store" in v["reason"]]
    assert engine_passed, [v["reason"] for v in views]
    realities = ("--reality", "lab-nao-on-competition-carpet", "--reality", "laggy-link")
    study = ("study", "--db", db, *realities, "--repeats", "1", "--local-workers", "1")
    lab_cli(*study, *here, "-l", free_endpoint())
    lab_cli("predictor", "--db", db)
    cid = engine_passed[0]["id"]
    again = json.loads(
        gate_cli("revalidate", "--candidate", cid, "--db", db, *here, "-l", free_endpoint())
    )
    (speed,) = again["candidate"]["speeds"]
    assert "stage 2 (predictor): P(transfer) " in speed["reason"], speed
    assert "(predictor model v1)" in speed["reason"]
    passed = speed["verdict"] == "validated"
    assert ("at least 0.5" in speed["reason"]) == passed
