"""The operator's command and the research command apart: ``dualsim-gate`` lists only what
an operator does at the robot and refuses its old research verbs with their new
spelling; ``dualsim-lab`` lists those and every benchmark, each with a --help that
explains it. In this process: parsers only, no store, no world (but for the sessions
of two commands side by side)."""

from __future__ import annotations

import argparse
import logging

import pytest

from evolver.gate import cli as gate_cli
from evolver.gate.offline import worker_session
from lab import cli as lab_cli

OPERATOR_VERBS = {"list", "approve", "ledger", "reject", "revalidate", "suggest", "measure"}
LAB_VERBS = {
    "study", "ablate", "rejudge", "elites", "predictor", "repertoire", "adapt", "report", "bench"
}  # fmt: skip


def verbs(parser: argparse.ArgumentParser) -> set[str]:
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(sub.choices)


def test_the_gate_lists_only_operator_verbs(capsys):
    assert verbs(gate_cli.build_parser()) == OPERATOR_VERBS
    with pytest.raises(SystemExit) as done:
        gate_cli.main(["--help"])
    out = capsys.readouterr().out
    assert done.value.code == 0 and "dualsim-lab" in out
    assert not any(f"    {verb} " in out for verb in ("study", "ablate", "rejudge", "predictor"))


@pytest.mark.parametrize("verb", ["study", "ablate", "rejudge", "predictor"])
def test_a_research_verb_on_the_gate_is_refused_with_its_new_spelling(verb, capsys, tmp_path):
    db = tmp_path / "run.db"
    assert gate_cli.main([verb, "--db", str(db)]) == 2
    err = capsys.readouterr().err
    assert err == f"dualsim-gate: error: dualsim-gate {verb} moved: use dualsim-lab {verb} " + (
        f"(see dualsim-lab {verb} --help)\n"
    )
    assert not db.exists()
    assert gate_cli.main(["-v", verb]) == 2  # wherever the verb stands among the words


def test_the_lab_lists_its_verbs_and_every_benchmark(capsys):
    assert verbs(lab_cli.build_parser()) == LAB_VERBS
    assert lab_cli.main(["bench", "--help"]) == 0
    out = capsys.readouterr().out
    assert all(f"  {name} " in out for name in lab_cli.BENCHES)
    assert lab_cli.main(["bench"]) == 2  # no benchmark named: the list, and bad input
    assert lab_cli.main(["bench", "nope"]) == 2
    assert "no such benchmark" in capsys.readouterr().err


@pytest.mark.parametrize(
    "words",
    [
        *([verb] for verb in sorted(LAB_VERBS - {"bench"})),
        *(["bench", name] for name in lab_cli.BENCHES),
    ],
    ids=" ".join,
)
def test_every_lab_verb_explains_itself(words, capsys):
    with pytest.raises(SystemExit) as done:
        lab_cli.main([*words, "--help"])
    out = capsys.readouterr().out
    assert done.value.code == 0
    assert out.startswith(f"usage: dualsim-lab {' '.join(words)} ")
    description = out.split("\n\n")[1]
    assert len(description.split()) >= 5, out


@pytest.mark.world
def test_two_commands_that_start_local_workers_listen_side_by_side(tmp_path):
    """Two studies at once on one machine: each listens for its own workers on a port of
    its own (a fixed default once made the second fail to start)."""
    first, second = (
        lab_cli.build_parser().parse_args(["study", "--db", str(tmp_path / f"{n}.db")])
        for n in ("a", "b")
    )
    log = logging.getLogger("test")
    with worker_session(first, log, "first"), worker_session(second, log, "second"):
        assert first.listen != second.listen
