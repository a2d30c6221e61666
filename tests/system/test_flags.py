"""Every command's flags against the one table in ``docs/reference/flags.md`` (kernel
tier: each command's parser is built in-process from its ``build_parser``, nothing runs).

Both ways: every flag a command (or subcommand, or benchmark) takes is in a row of the
table that lists that command, all of one option's spellings in the same row, and no
flag in two rows; every command a row lists takes that row's flags. Every old spelling
in the page's second table is refused by each command it lists, exit 2, with a line
naming the new spelling; and every spelling a parser refuses is in that table. The
command lines of the README, ``docs/`` (but the dated results, spelled as at their
commit) and the Makefile use only flags their command takes.
"""

from __future__ import annotations

import argparse
import importlib
import re
from functools import cache
from itertools import pairwise
from pathlib import Path

import pytest

from lab.cli import BENCHES
from runtime.cli import Refused

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "reference" / "flags.md"
#: Every command and the module whose ``build_parser()`` makes its parser (pyproject's
#: [project.scripts] names the same modules' ``main``).
COMMANDS = {
    "dualsim-model": "tools.model_files",
    "dualsim-eval": "sims.cli",
    "dualsim-demo": "sims.compare",
    "dualsim-worker": "sims.worker",
    "dualsim-evolver": "evolver.cli",
    "dualsim-gate": "evolver.gate.cli",
    "dualsim-lab": "lab.cli",
    "dualsim-export": "tools.export",
    "dualsim-render": "tools.render",
    "dualsim-mock-robot": "sims.mock_robot.cli",
    "dualsim-bridge": "nao_bridge.cli",
    "dualsim-tui": "tui.options",
    "dualsim-router": "deploy.router",
    "dualsim-pki": "deploy.cli",
}
#: Where the docs' command lines are read (docs/results/ is spelled as at each commit).
SOURCES = [
    ROOT / "README.md",
    ROOT / "Makefile",
    *sorted(p for p in (ROOT / "docs").rglob("*.md") if "results" not in p.parts and p != PAGE),
]
CODE = re.compile(r"`([^`]+)`")
COMMAND = re.compile(r"(?<![\w/-])(dualsim-[a-z]+(?:-[a-z]+)*)(?![\w-])")
OPTION = re.compile(r"(?<![\w-])(--?[A-Za-z][\w-]*)")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


@cache
def parsers() -> dict[str, argparse.ArgumentParser]:
    """Every command line's parser by its name: ``dualsim-gate approve``, ``dualsim-lab
    bench pool`` (the bench verb itself only hands its words on)."""
    out = {}
    for name, module in COMMANDS.items():
        parser = importlib.import_module(module).build_parser()
        subs = _subparsers(parser)
        out.update(
            {f"{name} {verb}": sub for verb, sub in subs.items()} if subs else {name: parser}
        )
    del out["dualsim-lab bench"]
    for bench, (module, _) in BENCHES.items():
        out[f"dualsim-lab bench {bench}"] = importlib.import_module(
            f"lab.bench.{module}"
        ).build_parser()
    return out


def taken(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    """The options a parser takes: not --help, not the old spellings it refuses."""
    return [
        a
        for a in parser._actions
        if a.option_strings and not isinstance(a, (argparse._HelpAction, Refused))
    ]


def refused(parser: argparse.ArgumentParser) -> list[Refused]:
    return [a for a in parser._actions if isinstance(a, Refused)]


def table(heading: str) -> list[list[str]]:
    """The rows (cells, ``\\|`` unescaped) of the table under ``## heading``."""
    text = PAGE.read_text("utf-8").split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in text.splitlines() if line.startswith("|")][2:]
    return [
        [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", row)[1:-1]] for row in rows
    ]


@cache
def groups() -> dict[str, list[str]]:
    raw = {re.sub(r"^\*|\*$", "", name): cell for name, cell in table("Command groups")}
    return {name: named(cell, raw) for name, cell in raw.items()}


def named(cell: str, raw: dict[str, str] | None = None) -> list[str]:
    """The commands a cell names: each in backticks, or a *group* expanded."""
    out = []
    for command, group in re.findall(r"`([^`]+)`|\*([^*]+)\*", cell):
        if command:
            out.append(command)
        else:
            out += named(raw[group], raw) if raw is not None else groups()[group]
    return out


def flag_rows() -> list[tuple[set[str], list[str]]]:
    """(the row's option strings, the commands that take them) per row of the table."""
    return [
        ({span.split()[0] for span in CODE.findall(flag)}, named(commands))
        for flag, _, commands in table("Flags")
    ]


def test_the_page_lists_every_command_it_checks():
    assert {c.split()[0] for c in parsers()} == set(COMMANDS)
    assert set(COMMANDS) == {
        line.split("=")[0].strip().strip('"')
        for line in (ROOT / "pyproject.toml")
        .read_text()
        .split("[project.scripts]")[1]
        .split("\n\n")[0]
        .splitlines()[1:]
    }


def test_each_flag_has_one_row_and_each_row_names_known_commands():
    seen: dict[str, int] = {}
    for i, (flags, commands) in enumerate(flag_rows()):
        assert flags and all(f.startswith("-") for f in flags), flags
        for f in flags:
            assert f not in seen, f"{f} is in two rows of {PAGE.name}"
            seen[f] = i
        unknown = set(commands) - set(parsers())
        assert not unknown, f"{sorted(flags)}: no such command {sorted(unknown)}"
        assert len(commands) == len(set(commands)), f"{sorted(flags)}: a command twice"


def test_every_flag_a_command_takes_is_in_the_table_with_that_command():
    rows = flag_rows()
    row_of = {f: i for i, (flags, _) in enumerate(rows) for f in flags}
    missing = []
    for command, parser in parsers().items():
        for action in taken(parser):
            spellings = action.option_strings
            if spellings[0] not in row_of:
                missing.append(f"{command}: {'/'.join(spellings)} (no row)")
                continue
            i = row_of[spellings[0]]
            assert all(row_of.get(s) == i for s in spellings), (
                f"{command}: {'/'.join(spellings)} are one option: give them one row"
            )
            if command not in rows[i][1]:
                missing.append(f"{command}: {'/'.join(spellings)} (its row omits the command)")
    assert not missing, "\n".join(missing)


def test_every_command_a_row_lists_takes_the_flag():
    wrong = []
    for flags, commands in flag_rows():
        for command in commands:
            spellings = {s for a in taken(parsers()[command]) for s in a.option_strings}
            wrong += [f"{command} does not take {f}" for f in sorted(flags - spellings)]
    assert not wrong, "\n".join(wrong)


def old_spellings() -> list[tuple[str, str, str]]:
    """(command, old spelling, what the refusal must name) per command of each row."""
    out = []
    for old, now, commands in table("Old spellings"):
        said = "not taken here" if now.startswith("not taken") else CODE.findall(now)[0]
        for spelling in CODE.findall(old):
            out += [(command, spelling, said) for command in named(commands)]
    return out


@pytest.mark.parametrize(("command", "old", "said"), old_spellings())
def test_an_old_spelling_is_refused_naming_the_new_one(command, old, said, capsys):
    positional = not old.startswith("-")
    with pytest.raises(SystemExit) as refusal:
        parsers()[command].parse_args(["x"] if positional else [old, "x"])
    err = capsys.readouterr().err
    assert refusal.value.code == 2
    line = err.strip().splitlines()[-1]
    assert line.startswith(f"{command}: error: ") and said in line, err


def test_every_spelling_a_parser_refuses_is_in_the_table():
    listed = {(command, old.lower()) for command, old, _ in old_spellings()}
    unlisted = [
        f"{command}: {action.old}"
        for command, parser in parsers().items()
        for action in refused(parser)
        if (command, action.old.lower()) not in listed
    ]
    assert not unlisted, "\n".join(unlisted)


def command_lines(path: Path) -> list[str]:
    """The command lines of a page: its code blocks' lines (continuations joined) and its
    inline code; of the Makefile, every line."""
    text = path.read_text("utf-8").replace("\\\n", " ")
    if path.suffix != ".md":
        return text.splitlines()
    blocks = re.findall(r"^```[^\n]*\n(.*?)^```", text, re.M | re.S)
    prose = re.sub(r"^```[^\n]*\n.*?^```", "", text, flags=re.M | re.S)
    return [line for b in blocks for line in b.splitlines()] + CODE.findall(prose)


def resolve(words: list[str]) -> tuple[str, list[str]]:
    """The command a line's words name (with its verb, and a benchmark's name)."""
    command, rest = words[0], words[1:]
    while rest and any(
        name == f"{command} {rest[0]}" or name.startswith(f"{command} {rest[0]} ")
        for name in parsers()
    ):
        command, rest = f"{command} {rest[0]}", rest[1:]
    return command, rest


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_docs_command_lines_use_only_flags_their_command_takes(path):
    wrong = []
    for line in command_lines(path):
        line = line.split(" #", 1)[0]
        starts = [m.start() for m in COMMAND.finditer(line)]
        for start, end in pairwise([*starts, len(line)]):
            command, rest = resolve(line[start:end].split())
            if command not in parsers():
                continue  # a command's name in prose, or one that is gone
            spellings = {s for a in taken(parsers()[command]) for s in a.option_strings}
            for flag in OPTION.findall(" ".join(rest)):
                if flag not in spellings | {"-h", "--help"}:
                    wrong.append(f"{command} {flag}: in {line.strip()!r}")
    assert not wrong, "\n".join(wrong)
