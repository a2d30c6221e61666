"""Dependencies point inward: a static check of every import in every package. ``tools``
(operator-side utilities, test doubles) and ``lab`` (offline research) are the top floor:
no role imports either, and the operator's tools do not reach into the lab."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
OURS = {"models", "runtime", "sims", "evolver", "nao_bridge", "tui", "deploy", "tools", "lab"}
SIMULATORS = {"pybullet", "pybullet_utils", "mujoco"}
#: No role imports another role, nor the top floor (the offline tools and the lab).
ROLES = {"sims", "evolver", "nao_bridge", "tui", "deploy"}
TOP = {"tools", "lab"}
#: What each package may never import.
FORBIDDEN = {
    "models": (OURS - {"models"}) | SIMULATORS | {"zenoh", "textual", "qi"},
    "runtime": (OURS - {"models", "runtime"}) | SIMULATORS | {"textual", "qi"},
    "sims": (ROLES - {"sims"}) | TOP | {"textual"},
    # The daemon applies a stored predictor with numpy; fitting one (scikit-learn) is the lab's.
    "evolver": (ROLES - {"evolver"}) | TOP | {"textual", "sklearn"},
    "nao_bridge": (ROLES - {"nao_bridge"}) | SIMULATORS | TOP | {"textual"},
    "tui": (ROLES - {"tui"}) | SIMULATORS | TOP,
    "deploy": (ROLES - {"deploy"}) | SIMULATORS | TOP | {"textual"},
    "tools": {"textual", "lab"},
    "lab": {"textual"},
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
    if package in {"models", "runtime", "sims", "lab"}:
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


def test_every_package_of_ours_is_checked_and_installed():
    """A new top-level package is in the table above and in the wheel: the lab is."""
    assert set(FORBIDDEN) == OURS
    text = (ROOT / "pyproject.toml").read_text("utf-8")
    assert all(f'"{p}*"' in text for p in OURS)


def test_the_daemon_holds_no_research_module():
    """What moved to the lab stays there: the evolver's gate applies a stored predictor
    (features, the model, its store, its stage) but fits, studies and ablates nothing."""
    gate = {f.stem for f in (ROOT / "evolver" / "gate").glob("*.py")}
    moved = {"study", "ablation", "rejudge", "ceiling", "robot_offset", "predictor", "play_cli"}
    assert not gate & moved
    assert {"features", "predictor_model", "predictor_store", "predictor_stage"} <= gate
