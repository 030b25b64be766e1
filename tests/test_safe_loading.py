"""No code path unpickles a file: checkpoints, sample files and bags come from users and other machines,
and unpickling one can run code from it. Read from the source with ast, so a comment or a string that
mentions the calls does not count and an aliased call still does."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("era_ros", "sim_node", "agent_node", "trainer", "arm_bridge", "experiments")


def unsafe_loads(source: str, name: str) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(source, filename=name)):
        if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
            continue
        owner = node.func.value.id if isinstance(node.func.value, ast.Name) else ""
        if owner in ("pickle", "cPickle", "dill") and node.func.attr in ("load", "loads"):
            found.append(f"{name}:{node.lineno}: {owner}.{node.func.attr}")
        if owner == "torch" and node.func.attr == "load":
            safe = any(k.arg == "weights_only" and isinstance(k.value, ast.Constant) and k.value.value is True
                       for k in node.keywords)
            if not safe:
                found.append(f"{name}:{node.lineno}: torch.load without weights_only=True")
    return found


def test_nothing_unpickles_a_file():
    found = [hit for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))
             for hit in unsafe_loads(p.read_text(), str(p.relative_to(ROOT)))]
    assert found == []


def test_the_check_sees_an_unsafe_call():
    probe = ("import pickle, torch\npickle.load(open('x', 'rb'))\ntorch.load('y')\n"
             "torch.load('z', weights_only=True)\ntorch.load('w', weights_only=False)\n")
    assert unsafe_loads(probe, "probe.py") == ["probe.py:2: pickle.load", "probe.py:3: torch.load without weights_only=True",
                                               "probe.py:5: torch.load without weights_only=True"]
