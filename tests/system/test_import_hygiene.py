"""Dependencies point inward: a static check of every import in every package."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
OURS = {"models", "runtime", "sims", "evolver", "nao_bridge", "tui", "deploy", "tools"}
SIMULATORS = {"pybullet", "pybullet_utils", "mujoco"}
#: No role imports another role, nor the offline tools.
ROLES = {"sims", "evolver", "nao_bridge", "tui", "deploy"}
#: What each package may never import.
FORBIDDEN = {
    "models": (OURS - {"models"}) | SIMULATORS | {"zenoh", "textual", "qi"},
    "runtime": (OURS - {"models", "runtime"}) | SIMULATORS | {"textual", "qi"},
    "sims": (ROLES - {"sims"}) | {"textual", "tools"},
    "evolver": (ROLES - {"evolver"}) | {"textual", "tools"},
    "nao_bridge": (ROLES - {"nao_bridge"}) | SIMULATORS | {"textual", "tools"},
    "tui": (ROLES - {"tui"}) | SIMULATORS | {"tools"},
    "deploy": (ROLES - {"deploy"}) | SIMULATORS | {"textual", "tools"},
    "tools": {"textual"},
}


def imported_roots(path: Path) -> set[str]:
    tree = ast.parse(path.read_text("utf-8"), filename=str(path))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_never_imports_what_it_must_not(package):
    files = sorted((ROOT / package).rglob("*.py"))
    if package in {"models", "runtime", "sims"}:
        assert files, f"{package} has no modules"
    offences = [
        f"{f.relative_to(ROOT)} imports {sorted(imported_roots(f) & FORBIDDEN[package])}"
        for f in files
        if imported_roots(f) & FORBIDDEN[package]
    ]
    assert not offences


def test_models_imports_only_the_standard_library_numpy_and_msgpack():
    allowed = set(sys.stdlib_module_names) | {"numpy", "msgpack", "models"}
    for f in (ROOT / "models").rglob("*.py"):
        extra = imported_roots(f) - allowed
        assert not extra, f"{f.relative_to(ROOT)} imports {sorted(extra)}"
