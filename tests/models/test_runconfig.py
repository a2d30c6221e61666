"""models.runconfig: the TOML run file; its defaults are the paper's values.

Every refusal must be an InputError naming the dotted key (module docstring).
"""

from __future__ import annotations

import json
import textwrap

import pytest

from models.errors import InputError
from models.motion.genome import GenomeCoding
from models.runconfig import GAConfig, PoolConfig, RunConfig, differences
from models.task.settings import default_settings


def write(tmp_path, text: str, name: str = "run.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), "utf-8")
    return path


def refused(tmp_path, text: str, *words: str) -> InputError:
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        RunConfig.load(path)
    for w in words:
        assert w in str(info.value), (w, str(info.value))
    return info.value


# --- defaults --------------------------------------------------------------------------------


def test_defaults_are_the_papers_values():
    c = RunConfig()
    assert c.population == 120
    assert c.generations == 500
    assert c.engine == "bullet"
    assert c.seed == 0
    assert c.ga.tournament_size == 3
    assert c.ga.crossover_rate == 0.2
    assert c.ga.mutation_rate == 0.01
    assert c.ga.elitism == 1
    assert c.genome.d_min == 0.1 and c.genome.d_step == 0.1
    assert c.sim == {}
    s = c.sim_settings()
    assert s.engine == "bullet"
    assert s.episode_s == 5.0  # T
    assert (s.timestep, s.solver_iterations) == (0.005, 10)  # dualsim-lab bench settings chose them
    assert c.pool == PoolConfig(batch_size=0, batch_timeout_s=60.0, pipeline=2)


def test_an_empty_file_gives_the_defaults(tmp_path):
    assert RunConfig.load(write(tmp_path, "")) == RunConfig()
    assert RunConfig.load(write(tmp_path, "[run]\n[ga]\n[sim]\n")) == RunConfig()


# --- loading ---------------------------------------------------------------------------------


def test_a_toml_file_loads_with_its_overrides(tmp_path):
    path = write(
        tmp_path,
        """
        [run]
        seed = 7
        population = 50
        generations = 20
        engine = "mujoco"
        perturbed_trials = 2
        world_fitness = "min"
        search = "map-elites"

        [ga]
        tournament_size = 5
        crossover_rate = 0.6
        mutation_rate = 0.05
        elitism = 2

        [genome]
        d_min = 0.2
        d_step = 0.05

        [sim]
        episode_s = 3.0
        solver_iterations = 50

        [pool]
        batch_size = 8
        batch_timeout_s = 30.0
        pipeline = 3

        [gate]
        kick_share = 0.4
        [[gate.stages]]
        engine = "mujoco"
        perturb = { floor_stiffness = [1e5, 1e6], friction_cones = ["pyramidal"] }
        """,
    )
    c = RunConfig.load(path)
    assert c.gate.stages[0].perturb.friction_cones == ("pyramidal",)
    assert (c.seed, c.population, c.generations, c.engine) == (7, 50, 20, "mujoco")
    assert c.perturbed_trials == 2 and len(c.evolution_scenarios()) == 3
    assert c.world_fitness == "min" and RunConfig().world_fitness == "mean"
    assert c.search == "map-elites" and RunConfig().search == "ga"
    assert c.gate.thresholds.kick_share == 0.4
    # what the store keeps (JSON) gives the same config back
    assert RunConfig.from_dict(json.loads(json.dumps(c.to_file_dict()))) == c
    assert c.ga == GAConfig(tournament_size=5, crossover_rate=0.6, mutation_rate=0.05, elitism=2)
    assert c.genome == GenomeCoding(d_min=0.2, d_step=0.05)
    assert c.pool == PoolConfig(batch_size=8, batch_timeout_s=30.0, pipeline=3)
    s = c.sim_settings()
    assert s.engine == "mujoco"
    assert s.episode_s == 3.0
    assert s.solver_iterations == 50
    assert s.timestep == default_settings("mujoco").timestep  # not overridden


def test_a_partial_file_keeps_the_other_defaults(tmp_path):
    c = RunConfig.load(write(tmp_path, "[ga]\nmutation_rate = 0.02\n"))
    assert c.ga.mutation_rate == 0.02
    assert c.ga.crossover_rate == 0.2 and c.ga.tournament_size == 3 and c.ga.elitism == 1
    assert c.population == 120 and c.generations == 500


def test_an_integer_is_accepted_for_a_number_and_becomes_a_float(tmp_path):
    c = RunConfig.load(write(tmp_path, "[ga]\ncrossover_rate = 1\nmutation_rate = 0\n"))
    assert c.ga.crossover_rate == 1.0 and isinstance(c.ga.crossover_rate, float)
    assert c.ga.mutation_rate == 0.0 and isinstance(c.ga.mutation_rate, float)


def test_a_sim_timestep_that_divides_the_control_period_is_accepted(tmp_path):
    for ts, substeps in [(0.01, 1), (0.005, 2), (0.002, 5), (0.001, 10)]:
        c = RunConfig.load(write(tmp_path, f"[sim]\ntimestep = {ts}\n"))
        assert c.sim_settings().timestep == ts
        assert c.sim_settings().substeps == substeps


# --- refusals naming the dotted key ----------------------------------------------------------


def test_an_unknown_friction_cone_is_refused_by_its_dotted_name(tmp_path):
    path = write(
        tmp_path, '[[gate.stages]]\nengine = "mujoco"\nperturb = { friction_cones = ["round"] }\n'
    )
    with pytest.raises(InputError, match=r"gate\.perturb\.friction_cones: \['round'\]"):
        RunConfig.load(path)


def test_an_unknown_world_fitness_is_refused_by_its_dotted_name(tmp_path):
    refused(tmp_path, '[run]\nworld_fitness = "median"\n', "run.world_fitness", "'median'", "min")


def test_an_unknown_search_is_refused_by_its_dotted_name(tmp_path):
    refused(tmp_path, '[run]\nsearch = "cma-es"\n', "run.search", "'cma-es'", "map-elites")


def test_an_unknown_section_is_refused(tmp_path):
    refused(tmp_path, "[evolution]\nrate = 1\n", "evolution", "unknown section")


@pytest.mark.parametrize(
    ("section", "key"),
    [
        ("run", "populaton"),
        ("ga", "mutation"),
        ("genome", "bits"),
        ("pool", "workers"),
        ("run", "ga"),
    ],
)
def test_an_unknown_key_in_a_section_is_refused(tmp_path, section, key):
    refused(tmp_path, f"[{section}]\n{key} = 1\n", f"{section}.{key}", "unknown key")


@pytest.mark.parametrize(
    ("section", "line", "dotted"),
    [
        ("run", 'population = "120"', "run.population"),
        ("run", "population = 120.0", "run.population"),
        ("run", "population = true", "run.population"),
        ("run", "seed = false", "run.seed"),
        ("run", "engine = 1", "run.engine"),
        ("ga", "tournament_size = 2.5", "ga.tournament_size"),
        ("ga", 'mutation_rate = "0.01"', "ga.mutation_rate"),
        ("ga", "mutation_rate = true", "ga.mutation_rate"),
        ("ga", "crossover_rate = false", "ga.crossover_rate"),
        ("ga", "elitism = [1]", "ga.elitism"),
        ("genome", 'd_min = "0.1"', "genome.d_min"),
        ("pool", "batch_timeout_s = true", "pool.batch_timeout_s"),
        ("pool", "pipeline = 2.0", "pool.pipeline"),
    ],
)
def test_a_wrong_type_is_refused(tmp_path, section, line, dotted):
    refused(tmp_path, f"[{section}]\n{line}\n", dotted, "must be")


@pytest.mark.parametrize(
    ("section", "line", "dotted"),
    [
        ("ga", "mutation_rate = 1.5", "ga.mutation_rate"),
        ("ga", "mutation_rate = -0.01", "ga.mutation_rate"),
        ("ga", "crossover_rate = -0.1", "ga.crossover_rate"),
        ("ga", "crossover_rate = 1.0001", "ga.crossover_rate"),
        ("ga", "mutation_rate = nan", "ga.mutation_rate"),
        ("ga", "crossover_rate = inf", "ga.crossover_rate"),
        ("ga", "tournament_size = 0", "ga.tournament_size"),
        ("ga", "elitism = -1", "ga.elitism"),
        ("run", "population = 1", "run.population"),
        ("run", "generations = 0", "run.generations"),
        ("run", "seed = -1", "run.seed"),
        ("genome", "d_min = 0.0", "genome.d_min"),
        ("pool", "pipeline = 0", "pool.pipeline"),
        ("pool", "batch_timeout_s = 0.0", "pool.batch_timeout_s"),
    ],
)
def test_an_out_of_range_value_is_refused(tmp_path, section, line, dotted):
    refused(tmp_path, f"[{section}]\n{line}\n", dotted)


def test_an_unknown_engine_is_refused(tmp_path):
    refused(tmp_path, '[run]\nengine = "ode"\n', "run.engine", "'ode'")


def test_tournament_larger_than_the_population_is_refused(tmp_path):
    refused(tmp_path, "[run]\npopulation = 10\n[ga]\ntournament_size = 11\n", "ga.tournament_size")
    c = RunConfig.load(write(tmp_path, "[run]\npopulation = 10\n[ga]\ntournament_size = 10\n"))
    assert c.ga.tournament_size == 10


def test_elitism_of_the_whole_population_is_refused(tmp_path):
    refused(tmp_path, "[run]\npopulation = 10\n[ga]\nelitism = 10\n", "ga.elitism")
    refused(tmp_path, "[run]\npopulation = 10\n[ga]\nelitism = 11\n", "ga.elitism")
    c = RunConfig.load(write(tmp_path, "[run]\npopulation = 10\n[ga]\nelitism = 9\n"))
    assert c.ga.elitism == 9


@pytest.mark.parametrize("key", ["gravity", "engine", "servo", "contacts"])
def test_a_bad_sim_key_is_refused(tmp_path, key):
    refused(tmp_path, f"[sim]\n{key} = 1\n", f"sim.{key}")


def test_a_sim_timestep_that_does_not_divide_the_control_period_is_refused(tmp_path):
    for ts in (0.003, 0.004, 0.02, -0.005):
        err = refused(tmp_path, f"[sim]\ntimestep = {ts}\n", "sim")
        assert "timestep" in str(err)


@pytest.mark.parametrize("ts", ["0", "0.0", "nan"])
def test_a_zero_or_nan_sim_timestep_is_an_input_error(tmp_path, ts):
    refused(tmp_path, f"[sim]\ntimestep = {ts}\n", "timestep")


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("solver_iterations = 2.5", "solver_iterations"),  # wrong type: an iteration count
        ("solver_iterations = -3", "solver_iterations"),
        ("episode_s = -1.0", "episode_s"),
        ("episode_s = 0.0", "episode_s"),
        ("episode_s = inf", "episode_s"),
    ],
)
def test_a_wrong_typed_or_out_of_range_sim_value_is_refused(tmp_path, line, key):
    """ "Unknown keys, wrong types and out-of-range values are refused with the key's
    dotted name" holds for [sim] too: T must be a positive finite time, the solver's
    iteration count a positive integer."""
    refused(tmp_path, f"[sim]\n{line}\n", "sim", key)


def test_a_non_number_sim_value_is_refused(tmp_path):
    refused(tmp_path, '[sim]\nepisode_s = "long"\n', "sim", "episode_s")


@pytest.mark.parametrize("text", ["run = 5\n", "ga = [1, 2]\n", 'sim = "fast"\n'])
def test_a_section_that_is_not_a_table_is_refused(tmp_path, text):
    name = text.split(" ")[0]
    refused(tmp_path, text, name, "table")


def test_a_file_that_is_not_toml_is_refused(tmp_path):
    err = refused(tmp_path, "[run\npopulation = = 3\n", "not TOML")
    assert "run.toml" in str(err)


def test_a_duplicate_key_is_refused(tmp_path):
    refused(tmp_path, "[run]\nseed = 1\nseed = 2\n", "not TOML")


def test_a_binary_file_is_refused(tmp_path):
    path = tmp_path / "run.toml"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(InputError, match=r"run\.toml"):
        RunConfig.load(path)


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(InputError, match=r"nope\.toml"):
        RunConfig.load(tmp_path / "nope.toml")


def test_errors_from_a_file_name_the_file(tmp_path):
    err = refused(tmp_path, "[ga]\nmutation_rate = 1.5\n", "run.toml", "ga.mutation_rate")
    assert "1.5" in str(err)


# --- overrides and identity ------------------------------------------------------------------


def test_with_overrides_ignores_none_and_applies_the_rest():
    base = RunConfig(seed=4, population=60)
    c = base.with_overrides(seed=None, population=None, generations=None, engine=None)
    assert c == base
    c = base.with_overrides(seed=9, population=None, generations=12)
    assert (c.seed, c.population, c.generations) == (9, 60, 12)
    assert base.seed == 4  # frozen: the original is untouched


def test_with_overrides_validates():
    with pytest.raises(InputError, match=r"run\.population"):
        RunConfig().with_overrides(population=1)
    with pytest.raises(InputError, match=r"ga\.tournament_size"):
        RunConfig().with_overrides(population=2)  # tournament 3 > 2
    with pytest.raises(InputError, match=r"run\.engine"):
        RunConfig().with_overrides(engine="ode")


def test_direct_construction_validates():
    with pytest.raises(InputError, match=r"ga\.elitism"):
        RunConfig(population=5, ga=GAConfig(elitism=5))
    with pytest.raises(InputError, match=r"sim\.frobnicate"):
        RunConfig(sim={"frobnicate": 1})


def test_config_id_is_stable_and_changes_with_any_value(tmp_path):
    a, b = RunConfig(), RunConfig()
    assert a.config_id() == b.config_id()
    assert len(a.config_id()) == 16
    int(a.config_id(), 16)  # hex
    # The same config from a file has the same id.
    from_file = RunConfig.load(write(tmp_path, "[run]\nseed = 0\n[ga]\nmutation_rate = 0.01\n"))
    assert from_file.config_id() == a.config_id()
    variants = [
        RunConfig(seed=1),
        RunConfig(population=121),
        RunConfig(generations=499),
        RunConfig(engine="mujoco"),
        RunConfig(ga=GAConfig(mutation_rate=0.02)),
        RunConfig(ga=GAConfig(crossover_rate=0.3)),
        RunConfig(ga=GAConfig(tournament_size=4)),
        RunConfig(ga=GAConfig(elitism=2)),
        RunConfig(genome=GenomeCoding(d_step=0.2)),
        RunConfig(sim={"episode_s": 4.0}),
        RunConfig(pool=PoolConfig(pipeline=3)),
        RunConfig(world_fitness="min"),
        RunConfig(search="map-elites"),
    ]
    ids = [v.config_id() for v in variants]
    assert a.config_id() not in ids
    assert len(set(ids)) == len(ids)


def test_to_dict_holds_every_section():
    d = RunConfig(sim={"episode_s": 4.0}).to_dict()
    assert d["population"] == 120
    assert d["ga"] == {
        "tournament_size": 3,
        "crossover_rate": 0.2,
        "mutation_rate": 0.01,
        "elitism": 1,
    }
    assert d["genome"] == {"d_min": 0.1, "d_step": 0.1}
    assert d["sim"] == {"episode_s": 4.0}
    assert d["pool"] == {"batch_size": 0, "batch_timeout_s": 60.0, "pipeline": 2}


def test_an_episode_longer_than_a_worker_accepts_is_refused_before_the_run(tmp_path):
    refused(
        tmp_path,
        "[sim]\nepisode_s = 3600.0\ntimestep = 0.00001\n",
        "sim: one evaluation would take 360,000,000 physics steps",
        "shorten episode_s",
    )
    c = RunConfig.load(write(tmp_path, "[sim]\nepisode_s = 60.0\ntimestep = 0.001\n"))
    assert c.sim_settings().episode_s == 60.0  # 60,000 steps: a long trial, but one a worker takes


def test_differences_name_each_key_and_stage_as_a_run_file_writes_them():
    stored = RunConfig.from_dict({"gate": {"speeds": [0.25, 1.0]}}).to_file_dict()
    wanted = RunConfig.from_dict(
        {
            "run": {"engine": "mujoco"},
            "gate": {"speeds": [0.25], "stages": [{"engine": "bullet"}, {"engine": "mujoco"}]},
        }
    ).to_file_dict()
    lines = differences(stored, wanted)
    assert 'gate.stages[0].engine = "bullet" (the database has "mujoco")' in lines
    assert "gate.speeds = [0.25] (the database has [0.25, 1.0])" in lines
    assert 'run.engine = "mujoco" (the database has "bullet")' in lines
    (added,) = [d for d in lines if d.startswith("gate.stages[1] = ")]
    assert added.endswith("… (the database has absent)") and len(added) < 130
    assert differences(stored, stored) == []


GENOME = "8" * 104


def test_seeds_are_genomes_kept_in_the_config_and_its_file(tmp_path):
    config = RunConfig.load(write(tmp_path, f'[run]\npopulation = 4\nseeds = ["{GENOME}"]\n'))
    assert config.seeds == (GENOME,)
    assert RunConfig.from_dict(json.loads(json.dumps(config.to_file_dict()))) == config
    assert config.config_id() != RunConfig(population=4).config_id()


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ('seeds = "8888"', ("run.seeds", "list of genomes")),
        ("seeds = [1]", ("run.seeds", "list of genomes")),
        ('seeds = ["88zz"]', ("run.seeds[0]", "non-hex")),
        ('seeds = ["888"]', ("run.seeds[0]", "104 digits")),
        (f"seeds = [{', '.join([repr(GENOME)] * 5)}]", ("run.seeds", "population 4")),
    ],
)
def test_bad_seeds_are_refused_by_their_key(tmp_path, line, words):
    refused(tmp_path, f"[run]\npopulation = 4\n{line}\n", *words)
