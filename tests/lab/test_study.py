"""``dualsim-lab study`` and ``ablate`` on a served run's store (refused while its
evolver holds it), and the ceiling no gate could beat."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from served_run import EVOLVERS, lab_cli, listed_json, stop_evolver

from evolver.gate.tables import GateStore
from evolver.store import RunStore
from lab.ceiling import ceiling, ceiling_text
from lab.study import judged_plays
from runtime.zenoh_cli import free_endpoint


def studied_json(db: Path, *args: str) -> dict:
    """``dualsim-lab study --json`` at speed 0.25 on one local worker per family."""
    study = lab_cli("study", "--db", str(db), "--json", "--speed", "0.25", *args)
    assert study.returncode == 0, study.stderr
    return json.loads(study.stdout)


def test_the_study_offline_after_the_evolver_stops(tmp_path, served_run):
    db, _session, _ = served_run
    candidates = listed_json(db)
    assert candidates and all("trials" in c and "verdict" in c for c in candidates)
    own = tmp_path / "my-nao.toml"  # a user's own reality file, beside a shipped one
    own.write_text(
        'format = "dualsim.reality/1"\nname = "my-nao"\nengine = "mujoco"\n'
        "[servo]\nstiffness_scale = 0.8\n[contacts]\nrobot_ground = 0.6\n"
    )
    # A study stores its plays: not while the evolver, the store's one writer, holds it.
    refused = subprocess.run(
        [
            *(sys.executable, "-m", "lab.cli", "study", "--db", str(db), "--speed", "0.25"),
            *("--reality", str(own), "-l", free_endpoint()),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert refused.returncode == 2 and "in use by another evolver" in refused.stderr
    stop_evolver(EVOLVERS[db])
    result = studied_json(db, "--repeats", "2", "--reality", str(own), "--reality", "soft-foam-mat")
    rows = result["rows"]
    names = ("my-nao", "soft-foam-mat")
    assert {(r["reality"], r["speed"]) for r in rows} == {(n, 0.25) for n in names}
    assert all(
        set(r) == {"reality", "speed", "verdict", "transferred", "no_kick", "fell"} for r in rows
    )
    for cell in result["pooled"]:
        for group in ("validated", "rejected"):
            r = cell[group]
            if r["total"]:
                lo, hi = r["ci95"]
                assert lo <= r["rate"] <= hi and r["rate"] == r["hits"] / r["total"]
    after = listed_json(db)
    judged = [sum(1 for c in cs if c["verdict"]) for cs in (candidates, after)]
    (top,) = result["ceiling"]  # what no gate could beat, from the same plays
    assert top["speed"] == 0.25 and 0 <= top["validated"] <= top["candidates"]
    assert judged[0] <= top["candidates"] <= judged[1]
    outcomes = ("transferred", "no_kick", "fell")
    counted = [sum(r[o] for r in rows if r["reality"] == n for o in outcomes) for n in names]
    for n in counted:  # every judged candidate twice on each reality
        assert 2 * judged[0] <= n <= 2 * judged[1]
    played = sum(counted) + result["unjudged_episodes"]
    assert 2 * 2 * len(candidates) <= played <= 2 * 2 * len(after)

    # Again on one reality, once each: the table is that study's, its plays replace the
    # two earlier ones of each candidate there.
    rows = studied_json(db, "--repeats", "1", "--reality", "soft-foam-mat")["rows"]
    assert {r["reality"] for r in rows} == {"soft-foam-mat"}
    last = listed_json(db)
    assert judged[0] <= sum(r[o] for r in rows for o in outcomes) <= len(last)

    # --skip-played plays only what has fewer plays stored than asked: here nothing, then
    # soft-foam-mat's second plays; my-nao's two plays each stay as they were.
    def stored() -> dict[str, list]:
        with RunStore(db) as store:
            plays = GateStore(store).studies()
        return {
            n: [(p.candidate, p.repeat, p.episode) for p in plays if p.reality == n] for n in names
        }

    kept = stored()
    again = ("--skip-played", "--reality", "soft-foam-mat", "--reality", str(own))
    nothing = lab_cli("study", "--db", str(db), "--speed", "0.25", "--repeats", "1", *again)
    assert nothing.returncode == 0 and "study: 0 episodes" in nothing.stderr, nothing.stderr
    assert stored() == kept
    first = last[0]["id"]  # --candidate: only it gets its second plays
    twice = ("--repeats", "2", "--candidate", first, *again)
    more = lab_cli("study", "--db", str(db), "--speed", "0.25", *twice)
    assert more.returncode == 0, more.stderr
    now = stored()
    assert now["my-nao"] == kept["my-nao"]
    repeats = {c["id"]: sorted(k for i, k, _ in now["soft-foam-mat"] if i == c["id"]) for c in last}
    assert repeats == {c["id"]: [0, 1] if c["id"] == first else [0] for c in last}
    unknown = lab_cli("study", "--db", str(db), "--candidate", "c9999-nothing", *again)
    assert unknown.returncode == 2 and "no candidate c9999-nothing" in unknown.stderr


def test_an_ablation_plays_each_difference_left_out_as_a_study_of_that_file_would(
    tmp_path, served_run
):
    db, _session, _ = served_run
    head = 'format = "dualsim.reality/1"\nname = "{}"\nengine = "mujoco"\nseed = 2\n'
    contacts = "[contacts]\nrobot_ground = 0.5\n"
    own = tmp_path / "my-nao.toml"
    own.write_text(
        head.format("my-nao") + "[servo]\nstiffness_scale = 0.6\ntorque_scale = 0.7\n" + contacts
    )
    bare = tmp_path / "bare.toml"  # what "without [servo]" should be, written by hand
    bare.write_text(head.format("bare") + contacts)

    refused = lab_cli("ablate", "--reality", str(own), "--db", str(db), "--speed", "0.4")
    assert refused.returncode == 2
    assert "--speed 0.4: the gate judges only 0.25, 0.3, 0.5, 1" in refused.stderr

    done = lab_cli("ablate", "--reality", str(own), "--db", str(db), "--speed", "0.25", "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert (result["reality"], result["repeats"]) == ("my-nao", 1)
    assert [(v["label"], v["left_out"]) for v in result["variants"]] == [
        ("as it is", []),
        ("without [servo]", ["servo.stiffness_scale", "servo.torque_scale"]),
        ("without servo.stiffness_scale", ["servo.stiffness_scale"]),
        ("without servo.torque_scale", ["servo.torque_scale"]),
        ("without [contacts]", ["contacts.robot_ground"]),
    ]
    for v in result["variants"]:
        outcomes = [p["outcome"] for p in v["plays"]]
        assert v["all"]["total"] == len(outcomes) >= 2 and v["speed"] == 0.25
        assert v["all"]["hits"] == outcomes.count("transferred")
    # Nothing of it is stored: the study table knows no ablation.
    with RunStore(db) as store:
        assert GateStore(store).studies() == []

    stop_evolver(EVOLVERS[db])  # a study stores its plays: the store to itself
    studied_json(db, "--repeats", "1", "--reality", str(bare))
    with RunStore(db) as store:
        plays, _ = judged_plays(GateStore(store), {("bare", 0.25)})
    by_hand = {p.candidate: (p.outcome, p.ball_dx) for p in plays}
    whole, ablated = (
        {p["candidate"]: (p["outcome"], p["ball_dx"]) for p in v["plays"]}
        for v in result["variants"][:2]
    )
    common = sorted(set(by_hand) & set(ablated))
    assert len(common) >= 2
    assert [ablated[c] for c in common] == [by_hand[c] for c in common]
    assert [whole[c] for c in common] != [by_hand[c] for c in common]  # the servo mattered


def test_the_ceiling_is_the_most_candidates_any_gate_could_validate_at_90_percent():
    rates = {"a": (10, 10), "b": (9, 10), "c": (7, 10), "d": (1, 10), "e": (0, 10)}
    assert ceiling(rates) == {
        "candidates": 5,
        "validated": 2,
        "validated_rate": 0.95,
        "rejected_rate": pytest.approx(8 / 30),
    }
    assert ceiling({"a": (8, 10)})["validated"] == 0
    # unequal plays: A with two candidates played once beats A with C
    uneven = ceiling({"A": (20, 20), "C": (16, 20), "D1": (0, 1), "D2": (0, 1)})
    assert uneven["validated"] == 3 and uneven["validated_rate"] == pytest.approx(20 / 22)
    assert (
        ceiling_text(ceiling(rates))
    ) == "at most 2 of 5 candidates (40%) transfer 95%; the other 3 transfer 27%"
