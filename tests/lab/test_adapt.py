"""``dualsim-lab adapt`` on a store written through the real stores' own APIs (nothing
evolved, nothing played): the pool, the four strategies side by side, and the refusal
where the study played nothing."""

from __future__ import annotations

import json
import math
import statistics

import pytest

from evolver.gate.tables import GateStore, StudyRow
from evolver.search.evolution import NOMINAL, playback_settings_id
from evolver.store import EvalKey, RunStore
from lab.cli import main
from models.gate.speeds import SpeedVerdict
from models.runconfig import RunConfig
from models.task.episode import Episode
from models.vocab import Strategy, Verdict

#: (candidate, ball direction of its nominal play (deg), GA fitness, predicted travel):
#: four alike kicks to the left, fittest and predicted farthest, one straight, one right.
KICKS = [
    ("c1", -40.0, 900.0, 0.60),
    ("c2", -38.0, 880.0, 0.59),
    ("c3", -36.0, 870.0, 0.58),
    ("c4", -34.0, 860.0, 0.57),
    ("c5", 0.0, 700.0, 0.50),
    ("c6", 40.0, 600.0, 0.48),
]
KEYS = {
    "reality",
    "speed",
    "strategy",
    "repeat",
    "plays_to_90",
    "plays_to_stop",
    "falls",
    "final_over_oracle",
    "oracle_m",
}


def episode(dx: float, direction: float = 0.0, fell: bool = False) -> Episode:
    dy = dx * math.tan(math.radians(direction))
    path = ((10.0, 0.0, 0.0, -0.01), (12.0, 0.0, 0.0, -0.02))
    return Episode("mujoco", 100.0, 5.0, fell, "", dx, dy, 12.0, 500, 0.1, path=path)


@pytest.fixture
def db(tmp_path):
    """Six candidates validated at 0.25 (c6 also at 1), and a study of two realities at
    0.25, three repeats each: on the slippery one only the right kick carries."""
    config = RunConfig(population=4, generations=1, engine="mujoco", perturbed_trials=1)
    sid = playback_settings_id(config)
    path = tmp_path / "r.db"
    with RunStore(path) as store:
        store.create_run(
            "r",
            config.to_file_dict(),
            config.config_id(),
            config.sim_settings().to_dict(),
            sid,
            config.evolution_world_ids(),
        )
        store.put_evaluations(
            [
                (EvalKey(f"m{c}", "mujoco", sid, NOMINAL.scenario_id()), f"g{c}", play, "w")
                for c, d, _, _ in KICKS
                for play in [episode(0.5, d)]
            ]
        )
        gate = GateStore(store)
        for c, _, fitness, predicted in KICKS:
            gate.add(c, f"g{c}", f"m{c}", 1, fitness)
            gate.put_speed(c, SpeedVerdict(0.25, Verdict.VALIDATED, "", 1.0, predicted))
        gate.put_speed("c6", SpeedVerdict(1.0, Verdict.VALIDATED, "", 1.0, 0.9))
        slippery = {"c6": 0.8, "c5": 0.2}
        gate.put_study(
            [
                StudyRow(c, "slippery", 0.25, k, episode(slippery.get(c, 0.05) + 0.01 * k))
                for c, *_ in KICKS
                for k in range(3)
            ]
            + [
                StudyRow(c, "as-modelled", 0.25, k, episode(p, fell=c == "c2" and k == 0))
                for c, _, _, p in KICKS
                for k in range(3)
            ]
        )
    return path


def adapt_json(capsys, *args: str) -> dict:
    assert main(["adapt", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_model_finds_the_one_kick_that_carries_sooner_than_the_gates_order(db, capsys):
    result = adapt_json(capsys, "--db", str(db), "--repeats", "4")
    rows = result["rows"]
    assert rows and all(set(r) == KEYS for r in rows)
    assert {r["strategy"] for r in rows} == {s.value for s in Strategy}
    assert {(r["reality"], r["speed"]) for r in rows} == {
        ("slippery", 0.25),
        ("as-modelled", 0.25),
    }
    assert len(rows) == 2 * len(Strategy) * 4
    mine = [r for r in rows if r["reality"] == "slippery" and r["strategy"] == Strategy.SUGGEST]
    order = [r for r in rows if r["reality"] == "slippery" and r["strategy"] == "gate-order"]
    assert all(r["plays_to_90"] is not None and r["final_over_oracle"] == 1.0 for r in mine)
    assert statistics.median(r["plays_to_90"] for r in mine) < statistics.median(
        r["plays_to_90"] for r in order
    )
    assert all(r["oracle_m"] == pytest.approx(0.81) for r in mine)
    assert all(r["plays_to_stop"] <= 10 for r in rows)
    # where the engine was right, its first kick is kept at once
    first = [r for r in rows if r["reality"] == "as-modelled" and r["strategy"] == "suggest"]
    assert all(r["plays_to_stop"] == 1 and r["plays_to_90"] == 1 for r in first)
    cells = result["summary"]["cells"]
    assert {c["pool"] for c in cells} == {6}
    assert {s["strategy"] for s in result["summary"]["strategies"]} == set(Strategy)


def test_a_budget_a_speed_and_a_reality_are_taken_and_the_text_reads(db, capsys):
    result = adapt_json(
        capsys, "--db", str(db), "--reality", "slippery", "--speed", "0.25", "--budget", "2"
    )
    assert {r["reality"] for r in result["rows"]} == {"slippery"}
    assert all(r["plays_to_stop"] <= 2 for r in result["rows"])
    assert main(["adapt", "--db", str(db), "--repeats", "2"]) == 0
    text = capsys.readouterr().out
    assert "slippery, speed 0.25: 6 kicks validated and played there" in text
    assert "over every reality and speed" in text and "gate-order" in text


def test_without_study_plays_it_refuses_naming_the_study_command(db, tmp_path, capsys):
    assert main(["adapt", "--db", str(db), "--reality", "soft-foam-mat"]) == 2
    err = capsys.readouterr().err
    assert "holds no study plays of soft-foam-mat" in err
    assert f"dualsim-lab study --db {db} --reality soft-foam-mat" in err
    assert main(["adapt", "--db", str(db), "--reality", "slippery", "--speed", "1"]) == 2
    assert "dualsim-lab study --db" in capsys.readouterr().err
    bare = tmp_path / "bare.db"
    with RunStore(bare):
        pass
    assert main(["adapt", "--db", str(bare)]) == 2
    assert "holds no study plays: play them first with dualsim-lab study" in (
        capsys.readouterr().err
    )
    assert main(["adapt", "--db", str(tmp_path / "none.db")]) == 2
    assert "none.db: no such file" in capsys.readouterr().err
