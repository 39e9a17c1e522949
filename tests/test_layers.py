"""The package layers: no package imports one above it, no two packages import each other.

Every import in ``whipple_rl/`` counts, also those inside functions (read with ``ast``, nothing is
imported). Run ``python -m pytest tests/test_layers.py -q`` after moving code between packages.
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "whipple_rl"

#: package -> packages it must never import (directly, at any depth of the module)
FORBIDDEN = {
    "bicycle": {"paths", "envs", "transforms", "trainers", "control", "evaluation", "explain"},
    "paths": {"bicycle", "envs", "transforms", "trainers", "control", "evaluation", "explain"},
    "settings": {"envs", "transforms", "trainers", "control", "evaluation", "explain"},
    "assets": {"bicycle", "paths", "envs", "transforms", "trainers", "control", "evaluation", "explain"},
    "scenarios": {"paths", "envs", "transforms", "trainers", "control", "evaluation", "explain"},
    "policy_file": {"envs", "transforms", "trainers", "control", "evaluation", "explain"},
    "envs": {"trainers", "control", "evaluation", "explain"},
    "transforms": {"trainers", "control", "evaluation", "explain"},
    # trainers may use the LQR baseline (a residual agent learns a correction to it), never the reverse
    "trainers": {"evaluation", "explain"},
    "control": {"envs", "transforms", "trainers", "evaluation", "explain"},
    "evaluation": {"explain"},
}


def _package(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "whipple_rl" and len(parts) > 1 else None


def _imports(path: Path) -> set[str]:
    """The whipple_rl modules that ``path`` imports anywhere in its code."""
    here = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                found.add(".".join(base + ([node.module] if node.module else [])))
            elif node.module:
                found.add(node.module)
    return {m for m in found if m.split(".")[0] == "whipple_rl"}


def package_imports() -> dict[str, set[str]]:
    """package -> the other packages it imports (``whipple_rl.X`` for X a package or a module)."""
    edges: dict[str, set[str]] = {}
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        own = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        for module in _imports(path):
            other = _package(module)
            if other and other != own:
                edges.setdefault(own, set()).add(other)
    return edges


def test_the_import_reader_sees_lazy_and_relative_imports():
    path = ROOT / "trainers" / "checkpoint.py"
    assert "whipple_rl.trainers.agent" in _imports(path)              # "from .agent import ..." in a function
    assert "whipple_rl.policy_file" in _imports(path)                 # a function-level absolute import


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_no_package_imports_a_higher_one(package):
    wrong = package_imports().get(package, set()) & FORBIDDEN[package]
    assert not wrong, f"whipple_rl.{package} imports {sorted(wrong)}"

