"""The package layering of docs/architecture.md: arrows point down the table only."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "mobigrasp"
COMMON = {"errors", "config", "parallel", "_version"}  # top-level modules any package may use

ALLOWED: dict[str, set[str]] = {
    "geometry": set(),
    "objects": {"geometry"},
    "grasping": {"geometry", "objects"},
    "perception": {"geometry", "objects", "grasping"},
    "localization": {"geometry", "perception"},
    "robot": {"geometry", "grasping"},
    "planning": {"geometry", "grasping", "robot"},
    "sim": {"geometry", "objects", "grasping", "perception", "localization", "robot", "planning"},
    "pipeline": {
        "geometry", "objects", "grasping", "perception", "localization", "robot", "planning", "sim"
    },
}


def _imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return {n.split(".")[1] for n in names if n.startswith("mobigrasp.")}


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_package_imports_only_what_it_may(package: str) -> None:
    folder = SRC / package
    if not folder.is_dir():
        pytest.fail(f"package {package} is missing")
    allowed = ALLOWED[package] | COMMON | {package}
    for path in folder.rglob("*.py"):
        bad = _imported_packages(path) - allowed
        assert not bad, f"{path.relative_to(SRC)} imports {sorted(bad)}; {package} may use {sorted(allowed)}"
