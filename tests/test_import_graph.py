"""The house rules on who imports whom (DESIGN.md), read from the source: a robot driver replaces
sim_node without touching anything else, agent_node deploys without the trainer, and era_ros is what
the others share, so it imports none of them. Inside era_ros, cli/ sits on top of what it commands;
inside the trainer, commands import the cores and no core imports a command; the research probes in
experiments/ import the product and nothing imports them."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("era_ros", "sim_node", "agent_node", "trainer", "arm_bridge", "experiments")
# Each trainer wing and the wings it may import (DESIGN.md): run/ is what every run shares, the cores sit
# on it side by side, the pipeline joins them, and the commands sit on top of everything.
TRAINER_WINGS = {"run": set(), "epl": {"run"}, "rl": {"run"}, "evaluation": {"run"},
                 "pipeline": {"run", "epl", "rl", "evaluation"},
                 "commands": {"run", "epl", "rl", "evaluation", "pipeline"}}


def imported_modules(path: Path) -> set[str]:
    """Dotted names of the modules a file imports, at any depth (lazy imports inside functions count)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 else []
        found |= set(names)
    return found


def imported_packages(path: Path) -> set[str]:
    """Top-level project packages a module imports."""
    return {n.split(".")[0] for n in imported_modules(path)} & set(PACKAGES)


def imports_of(package: str) -> dict[str, set[str]]:
    return {str(p.relative_to(ROOT)): imported_packages(p) for p in (ROOT / package).rglob("*.py")}


@pytest.mark.parametrize("package, forbidden", [
    ("era_ros", {"sim_node", "agent_node", "trainer", "arm_bridge", "experiments"}),
    ("agent_node", {"sim_node", "trainer", "arm_bridge", "experiments"}),
    ("trainer", {"sim_node", "arm_bridge", "experiments"}),
    ("sim_node", {"agent_node", "trainer", "arm_bridge", "experiments"}),
    ("arm_bridge", {"sim_node", "agent_node", "trainer", "experiments"}),   # a robot driver, beside the simulator
    ("tests", {"experiments"}),
])
def test_import_rules(package, forbidden):
    offenders = {path: sorted(found & forbidden) for path, found in imports_of(package).items() if found & forbidden}
    assert not offenders, f"{package} must not import {sorted(forbidden)}: {offenders}"


def test_the_checker_sees_lazy_and_dotted_imports(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("import os\nfrom era_ros.contract import topics\n\ndef f():\n    import sim_node.node\n")
    assert imported_packages(module) == {"era_ros", "sim_node"}


def test_era_ros_cli_sits_on_top():
    offenders = {path: sorted(m for m in found if m.startswith("era_ros.cli"))
                 for path, found in modules_of("era_ros").items()
                 if not path.startswith("era_ros/cli/") and any(m.startswith("era_ros.cli") for m in found)}
    assert not offenders, f"only era_ros/cli may import era_ros.cli: {offenders}"


def test_trainer_wings_import_only_the_wings_below_them():
    wings = {p.name for p in (ROOT / "trainer").iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert wings == set(TRAINER_WINGS)
    offenders = {}
    for path, found in modules_of("trainer").items():
        parts = Path(path).parts
        wing = parts[1] if len(parts) > 2 else None      # None: trainer/__init__.py
        used = {m.split(".")[1] for m in found if m.startswith("trainer.")}
        allowed = TRAINER_WINGS.get(wing, set()) | ({wing} if wing else set())
        if used - allowed:
            offenders[path] = sorted(used - allowed)
    assert not offenders, f"trainer wings import only the wings below them ({TRAINER_WINGS}): {offenders}"


def modules_of(package: str) -> dict[str, set[str]]:
    return {str(p.relative_to(ROOT)): imported_modules(p) for p in (ROOT / package).rglob("*.py")}


def test_node_programs_are_side_effect_free_at_import():
    """Importing a node's program changes no signal handler, and the agent node's loads no torch: its
    early-stop handler is installed in main(), before the heavy imports (tests/faults/test_signals.py
    checks the stop itself)."""
    import subprocess
    import sys

    from importlib.metadata import entry_points

    modules = sorted({ep.value.split(":")[0] for ep in entry_points(group="console_scripts")
                      if ep.value.split(".")[0] in PACKAGES})
    probe = ("import importlib, signal, sys\n"
             "handlers = [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)]\n"
             f"for name in {modules!r}:\n"
             "    importlib.import_module(name)\n"
             "    assert [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)] == handlers, name\n"
             "    if name == 'agent_node.node':\n"
             "        assert 'torch' not in sys.modules, name\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert "agent_node.node" in modules and out.returncode == 0, out.stderr


def test_the_era_command_builds_its_parser_without_torch():
    """Every `era` process (each graph's launcher, each recorder) builds the parser of every verb first:
    with torch and transformers in it, each paid about 5 s of imports on this machine before doing
    anything. Verbs import their heavy parts when they run."""
    import subprocess
    import sys

    probe = ("import sys\nfrom era_ros.cli.main import build_parser\nbuild_parser()\n"
             "heavy = sorted(m for m in ('torch', 'transformers') if m in sys.modules)\nassert not heavy, heavy\n")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
