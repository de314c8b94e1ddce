"""The import rules of ARCHITECTURE.md, enforced on the source tree."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vinenav"

# package -> vinenav sub-packages it must never import
FORBIDDEN = {
    "evaluation": {"sim", "fusion", "io", "odometry", "groundtruth", "pipeline", "report", "cli"},
    "fusion": {"io", "sim", "odometry", "pipeline", "report", "cli"},
    "sim": {"odometry", "fusion", "groundtruth", "evaluation", "pipeline", "report", "cli"},
    "io": {"evaluation", "fusion", "sim", "odometry", "groundtruth", "pipeline", "report", "cli"},
    "report": {"io", "pipeline", "cli", "sim", "fusion"},
    "types": {"io", "evaluation", "fusion", "sim", "pipeline", "report", "cli"},
    "geometry": {"io", "evaluation", "fusion", "sim", "pipeline", "report", "cli", "types"},
}


def imported_subpackages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if parts[0] == "vinenav" and len(parts) > 1:
                found.add(parts[1])
    return found


def modules_of(package: str) -> list[Path]:
    single = SRC / f"{package}.py"
    return [single] if single.exists() else sorted((SRC / package).rglob("*.py"))


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_respects_import_rules(package: str):
    for module in modules_of(package):
        bad = imported_subpackages(module) & FORBIDDEN[package]
        assert not bad, f"{module.relative_to(SRC)} imports vinenav.{sorted(bad)}"


def test_no_module_imports_evo():
    for module in SRC.rglob("*.py"):
        tree = ast.parse(module.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert all(a.name.split(".")[0] != "evo" for a in node.names), module
            if isinstance(node, ast.ImportFrom) and node.module:
                assert node.module.split(".")[0] != "evo", module
