"""Each product module within its bounds: short enough to read whole, and touching only
what another module offers (a static check, ``ast`` only)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PRODUCT = ("models", "runtime", "sims", "evolver", "nao_bridge", "tui", "deploy", "lab", "tools")
MAX_LINES = 400
#: Over the limit for now, each with why; an entry that is no longer over it must go.
KNOWN_LONG: set[str] = set()
#: The modules that own a run store's connection and its transactions.
STORE = {ROOT / "evolver" / "store.py", ROOT / "evolver" / "store_access.py"}


def product_modules() -> list[Path]:
    return [f for package in PRODUCT for f in sorted((ROOT / package).rglob("*.py"))]


def test_no_product_module_is_over_400_lines():
    """A module a reader takes in at one sitting; a longer one is split by what its
    parts do, not cut where it crosses the line."""
    lengths = {
        str(f.relative_to(ROOT)): len(f.read_text("utf-8").splitlines()) for f in product_modules()
    }
    long = {name: n for name, n in lengths.items() if n > MAX_LINES}
    assert set(long) <= KNOWN_LONG, f"over {MAX_LINES} lines: {long}"
    assert set(long) >= KNOWN_LONG, f"no longer over {MAX_LINES}: {KNOWN_LONG - set(long)}"


def private_store_uses(source: str, where: str = "<source>") -> list[str]:
    """``<...store>._name``: a private member of a run store reached from outside."""
    found = []
    for node in ast.walk(ast.parse(source, filename=where)):
        if not isinstance(node, ast.Attribute) or not node.attr.startswith("_"):
            continue
        if node.attr.startswith("__"):
            continue
        owner = node.value
        name = owner.id if isinstance(owner, ast.Name) else getattr(owner, "attr", "")
        if name.lower().endswith("store"):
            found.append(f"{where}:{node.lineno}: {name}.{node.attr}")
    return found


def test_the_stores_tables_go_through_its_public_transactions():
    """The gate's tables and the predictor's use ``RunStore.transaction()`` and
    ``snapshot()``, not the store's private connection, lock or helpers."""
    found = [
        use
        for f in product_modules()
        if f not in STORE
        for use in private_store_uses(f.read_text("utf-8"), str(f.relative_to(ROOT)))
    ]
    assert not found


def test_the_private_use_check_sees_one():
    source = "with self.store._tx() as db:\n    run_store._db.execute('')\nself._read()\n"
    found = [use.split(": ", 1)[1] for use in private_store_uses(source)]
    assert found == ["store._tx", "run_store._db"]
