"""The house rules on who imports whom (DESIGN.md), read from the source: a robot driver replaces
sim_node without touching anything else, agent_node deploys without the trainer, and era_ros is what
the others share, so it imports none of them."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("era_ros", "sim_node", "agent_node", "trainer", "arm_bridge")


def imported_packages(path: Path) -> set[str]:
    """Top-level project packages a module imports, at any depth (lazy imports inside functions count)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 else []
        found |= {n.split(".")[0] for n in names} & set(PACKAGES)
    return found


def imports_of(package: str) -> dict[str, set[str]]:
    return {str(p.relative_to(ROOT)): imported_packages(p) for p in (ROOT / package).rglob("*.py")}


@pytest.mark.parametrize("package, forbidden", [
    ("era_ros", {"sim_node", "agent_node", "trainer", "arm_bridge"}),
    ("agent_node", {"sim_node", "trainer", "arm_bridge"}),
    ("trainer", {"sim_node", "arm_bridge"}),
    ("sim_node", {"agent_node", "trainer", "arm_bridge"}),
    ("arm_bridge", {"sim_node", "agent_node", "trainer"}),   # a robot driver, beside the simulator
])
def test_import_rules(package, forbidden):
    offenders = {path: sorted(found & forbidden) for path, found in imports_of(package).items() if found & forbidden}
    assert not offenders, f"{package} must not import {sorted(forbidden)}: {offenders}"


def test_the_checker_sees_lazy_and_dotted_imports(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("import os\nfrom era_ros.contract import topics\n\ndef f():\n    import sim_node.node\n")
    assert imported_packages(module) == {"era_ros", "sim_node"}
