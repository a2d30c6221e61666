"""The project's words are the members of :mod:`models.vocab`, never bare strings: a
static check of every product module (``ast``, no import of the module checked).

The rule: a string literal equal to one of the vocabulary's values (``"fell"``,
``"validated"``, ``"bullet"``, ...) is an offence where it stands for that word, that is

- an operand of a comparison (``==``, ``!=``, ``in``, ``not in``), or an element of a
  tuple, list or set literal that is one;
- what a function returns (either branch of a conditional expression too);
- an argument of a call (an element of a literal argument too), except the calls that
  take text: str methods (``startswith``, ``split``, ...), XML elements, logging, print;
- a key of a dict whose keys are all words (a table over the words, as a colour map);
- a ``case`` pattern;
- the value given to a name that says it holds a word (a part of the name is ``state``,
  ``verdict``, ``outcome``, ``kind``, ``engine``, ``validator`` or ``target``, plural
  too): a keyword argument, a parameter's default, an assignment.

A few words are also the names of fields, columns or verbs (:data:`HOMONYMS`); where
they may be such a name (an argument, a dict key, a comparison with a key) they are not
checked: only their returns, their comparisons with a role-named operand
(``record.state != "finished"``) and the values given to role-named names are.

Log and message text is never an offence: it is a longer string or an f-string. A wire
format or a stored value is unchanged by the member (a ``StrEnum`` member is its own
string), so the rule holds each spelling in one place without changing what older stores
and peers read.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from enum import StrEnum
from pathlib import Path

import models.vocab

ROOT = Path(__file__).resolve().parents[2]
PRODUCT = ("models", "runtime", "sims", "evolver", "nao_bridge", "tui", "deploy", "lab", "tools")
VOCABULARY = frozenset(
    member.value
    for enum in vars(models.vocab).values()
    if isinstance(enum, type) and issubclass(enum, StrEnum) and enum is not StrEnum
    for member in enum
)
#: Calls whose string arguments are text, not words of the vocabulary.
TEXT_CALLS = frozenset(
    {
        *("startswith", "endswith", "removeprefix", "removesuffix", "split", "rsplit"),
        *("partition", "rpartition", "replace", "find", "rfind", "strip", "join", "format"),
        *("Element", "SubElement"),
        *("debug", "info", "warning", "error", "exception", "critical", "log", "print"),
    }
)
#: Words that are also names: ``engine`` a message's and a table's field, ``predictor`` a
#: lab verb and a report's field, ``stopped`` a field of the e-stop's acknowledgement,
#: ``finished`` a generation's time.
HOMONYMS = frozenset({"engine", "predictor", "stopped", "finished"})
#: A name that holds a word of the vocabulary has one of these as a part.
ROLES = re.compile(r"(^|_)(state|verdict|outcome|kind|engine|validator|target)s?(_|$)")


def _strings(node: ast.AST | None) -> Iterator[ast.Constant]:
    """The string literals that ``node`` is, or holds as a literal's element."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        yield node
    elif isinstance(node, ast.Tuple | ast.List | ast.Set):
        for element in node.elts:
            yield from _strings(element)
    elif isinstance(node, ast.IfExp):
        yield from _strings(node.body)
        yield from _strings(node.orelse)


def _name(node: ast.AST) -> str:
    """The last identifier of a name, an attribute or a call's function ("" if none)."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
        return str(node.slice.value)  # row["state"]
    if isinstance(node, ast.Call):
        first = node.args[0] if node.args else None
        if _name(node.func) == "get" and isinstance(first, ast.Constant):
            return str(first.value)  # entry.get("kind")
        return _name(node.func)
    return ""


def _holds_a_word(name: str | None) -> bool:
    return name is not None and ROLES.search(name.lower().lstrip("_")) is not None


def _uses(node: ast.AST) -> Iterator[tuple[str, ast.AST | None, bool]]:
    """(how, expression, whether a homonym there is the word too) for every place in
    ``node`` where a literal stands for a word."""
    if isinstance(node, ast.Compare):
        operands = (node.left, *node.comparators)
        named = any(_holds_a_word(_name(o)) for o in operands)
        for operand in operands:
            yield "compared", operand, named
    elif isinstance(node, ast.Return):
        yield "returned", node.value, True
    elif isinstance(node, ast.Dict):
        keys = [k for k in node.keys if k is not None]
        if keys and all(isinstance(k, ast.Constant) and k.value in VOCABULARY for k in keys):
            for key in keys:
                yield "a dict key", key, False
    elif isinstance(node, ast.MatchValue):
        yield "a case", node.value, True
    elif isinstance(node, ast.Call) and _name(node.func) not in TEXT_CALLS:
        for arg in node.args:
            yield "passed", arg, False
        for kw in node.keywords:
            yield f"passed as {kw.arg}", kw.value, _holds_a_word(kw.arg)
    elif isinstance(node, ast.arguments):
        positional = [*node.posonlyargs, *node.args]
        with_defaults = positional[len(positional) - len(node.defaults) :]
        for arg, default in zip(with_defaults, node.defaults, strict=True):
            if _holds_a_word(arg.arg):
                yield f"the default of {arg.arg}", default, True
        for arg, kw_default in zip(node.kwonlyargs, node.kw_defaults, strict=True):
            if kw_default is not None and _holds_a_word(arg.arg):
                yield f"the default of {arg.arg}", kw_default, True
    elif isinstance(node, ast.Assign | ast.AnnAssign):
        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        for target in targets:
            if _holds_a_word(_name(target)):
                yield f"given to {_name(target)}", node.value, True


def bare_words(source: str, where: str = "<source>") -> list[str]:
    """Each vocabulary word written as a bare literal where it stands for the word."""
    found = []
    for node in ast.walk(ast.parse(source, filename=where)):
        for how, expression, homonyms_too in _uses(node):
            for literal in _strings(expression):
                word = literal.value
                if word in VOCABULARY and (homonyms_too or word not in HOMONYMS):
                    found.append(f"{where}:{literal.lineno}: {literal.value!r} {how}")
    return found


def product_modules() -> list[Path]:
    return [f for package in PRODUCT for f in sorted((ROOT / package).rglob("*.py")) if f.is_file()]


def test_product_code_says_each_word_by_its_member():
    vocab = ROOT / "models" / "vocab.py"
    offences = [
        offence
        for f in product_modules()
        if f != vocab
        for offence in bare_words(f.read_text("utf-8"), str(f.relative_to(ROOT)))
    ]
    assert not offences, "use the member of models.vocab:\n" + "\n".join(offences)


def test_no_kick_is_a_word_of_the_vocabulary():
    assert {"no_kick", "transferred", "fell", "validated", "finished", "predictor"} <= VOCABULARY


def test_the_rule_finds_each_use_of_a_word():
    source = """
if state == "fell": pass
if c.state in ("evolved", "validating"): pass
def f(x, target="mock", *, engine="bullet"):
    return "transferred" if x else "no_kick"
colours = {"validated": "green"}
if entry.get("kind") == "predictor": pass
gate.transition(cid, "approved", "why", actor)
ex.finish(state="aborted")
self._state = "running"
OUTCOMES = ("transferred", "fell")
match verdict:
    case "marginal": pass
"""
    found = sorted(line.split(": ", 1)[1] for line in bare_words(source))
    assert found == sorted(
        [
            "'fell' compared",
            "'evolved' compared",
            "'validating' compared",
            "'mock' the default of target",
            "'bullet' the default of engine",
            "'validated' a dict key",
            "'predictor' compared",
            "'approved' passed",
            "'aborted' passed as state",
            "'running' given to _state",
            "'transferred' given to OUTCOMES",
            "'fell' given to OUTCOMES",
            "'transferred' returned",
            "'no_kick' returned",
            "'marginal' a case",
        ]
    )


def test_the_rule_leaves_text_alone():
    source = """
log.info("fell")
print("running")
log.warning("candidate %s fell", cid)
raise GateError(f"{cid} is {state}, not validated")
if model.lower().startswith("nao"): pass
root = ET.Element("mujoco", model="nao")
rows = [("fell", "yes"), ("aborted", "no")]
name = "the validated one"
def grant(robots=("nao",)): pass
if key in ("engine", "servo"): pass
row = {"engine": engine, "kind": kind}
report = {"validated": 3, "lift": 1.5}
if args.command == "predictor": pass
fields.bool("stopped")
"""
    assert bare_words(source) == []
