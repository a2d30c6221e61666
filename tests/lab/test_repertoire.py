"""The repertoire a run's evaluations make: the best genome of each cell, from what the
store holds of evolution's plays (nothing played again), and ``dualsim-lab repertoire``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from evolver.search.evolution import playback_settings_id
from evolver.search.repertoire import Offer, build, offers_of
from evolver.store import EvalKey, RunStore
from lab.cli import main as lab_main
from models.runconfig import RunConfig
from models.task.episode import Episode

BIN = Path(sys.executable).parent


def test_each_cell_keeps_its_best_and_the_first_of_equals():
    offers = [
        Offer("a", 300.0, (0.0, 10.0, 0.0)),
        Offer("b", 500.0, (1.0, 11.0, 0.001)),  # the same cell as a, better
        Offer("c", 500.0, (2.0, 12.0, 0.002)),  # as good as b: b stays
        Offer("d", 100.0, (-40.0, 40.0, -0.07)),  # a cell of its own
        Offer("e", 50.0, (80.0, 90.0, 1.0)),  # out of bounds: the edge cell
    ]
    rep = build(offers)
    assert [e.genome for e in rep.elites] == ["b", "d", "e"]
    assert rep.offered == 5 and rep.cells == 9 * 9 * 5
    assert rep.coverage == pytest.approx(3 / 405)
    assert rep.qd_score == pytest.approx(650.0)
    assert rep.elites[2].cell == (8, 8, 4)
    assert build([]).elites == ()


def play(dx: float, dy: float, fitness: float, path: bool = True) -> Episode:
    samples = ((10.0, 0.0, 0.0, -0.01), (12.0, 0.0, 0.0, -0.02)) if path else ()
    return Episode("mujoco", fitness, 5.0, False, "", dx, dy, 12.0, 500, 0.1, path=samples)


def test_offers_are_genomes_played_in_every_world_scored_as_the_ga_scored_them(tmp_path):
    config = RunConfig(population=4, generations=1, engine="mujoco", perturbed_trials=1)
    sid, worlds = playback_settings_id(config), config.evolution_world_ids()
    with RunStore(tmp_path / "r.db") as store:
        settings = config.sim_settings()
        store.create_run(
            "r", config.to_file_dict(), config.config_id(), settings.to_dict(), sid, worlds
        )
        rows = [
            (EvalKey("m1", "mujoco", sid, worlds[0]), "g1", play(0.3, 0.3, 400.0), "w"),
            (EvalKey("m1", "mujoco", sid, worlds[1]), "g1", play(0.1, 0.0, 200.0), "w"),
            (EvalKey("m2", "mujoco", sid, worlds[0]), "g2", play(0.3, 0.0, 900.0), "w"),
            (EvalKey("m3", "mujoco", sid, worlds[0]), "g3", play(0.3, 0.0, 800.0, False), "w"),
            (EvalKey("m3", "mujoco", sid, worlds[1]), "g3", play(0.3, 0.0, 800.0, False), "w"),
            (EvalKey("m4", "bullet", sid, worlds[0]), "g4", play(0.3, 0.0, 999.0), "w"),
            (EvalKey("m4", "bullet", sid, worlds[1]), "g4", play(0.3, 0.0, 999.0), "w"),
        ]
        store.put_evaluations(rows)
        offers = offers_of(store)
    # g2 lacks a world, g3 a path, g4 is another engine's: only g1, scored as the mean,
    # placed by its nominal play
    assert offers == [Offer("g1", 300.0, (pytest.approx(45.0), 12.0, -0.02))]


@pytest.mark.world
def test_the_repertoire_of_a_real_run_from_the_command_line(tmp_path, judged_run, capsys):
    """The command's own entry point in this process (a process each cost the pyribs
    import, seconds each)."""
    db = judged_run.copy_to(tmp_path)
    capsys.readouterr()
    assert lab_main(["repertoire", "--db", str(db), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    with RunStore(db) as store:
        offers = offers_of(store)
    assert rep["offered"] == len(offers) == len({o.genome for o in offers}) > 0
    assert 0 < len(rep["elites"]) <= len(offers)
    best = max(o.fitness for o in offers)
    assert rep["elites"][0]["fitness"] == best
    assert rep["qd_score"] == pytest.approx(sum(e["fitness"] for e in rep["elites"]))
    assert lab_main(["repertoire", "--db", str(db), "--top", "1"]) == 0
    text = capsys.readouterr().out
    assert f"{len(offers)} genomes offered, {len(rep['elites'])} elites in 405 cells" in text
    assert lab_main(["repertoire", "--db", str(tmp_path / "none.db")]) == 2
    assert "none.db: no such file" in capsys.readouterr().err
