"""The whole `era demo` pipeline at toy scale: collect through the graph, EPL on ERA's curriculum, PPO over two
namespaces, evaluate the three models through the harness. Slow (a few minutes on 2 cores): `make test-slow`."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_demo_runs_end_to_end(tmp_path):
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "demo", "--train-episodes", "3", "--seen-episodes", "1",
                          "--eval-episodes", "1", "--eval-subsets", "base,spatial",
                          "--size", "xs", "--train-steps", "4", "--max-new-tokens", "32", "--ppo-iterations", "1",
                          "--ppo-episodes", "2", "--workdir",
                          str(tmp_path / "demo"), "--json"], cwd=ROOT, capture_output=True, text=True, timeout=900,
                         env={**os.environ, "ERA_HOME": str(tmp_path / "home")})
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["collect"]["subsets"]["base"]["success"] == 3
    assert result["epl"]["env_anc+traj_aug"]["steps"] > 4   # ERA's curriculum: an epoch of the pool, then 4 steps
    assert (tmp_path / "demo" / "scenes" / "metadata.yaml").exists()   # the pool: 10 x 3 fresh scenes
    assert set(result["eval"]) == {"untrained", "EPL (env_anc+traj_aug)", "EPL (env_anc+traj_aug) + RL"}
    assert len(result["ppo"]) == 1
    for runs in result["eval"].values():
        assert runs["seen"]["split"] == "train" and set(runs["seen"]["subsets"]) == {"base"}
        assert runs["eval"]["split"] == "eval" and set(runs["eval"]["subsets"]) == {"base", "spatial"}
    demo = tmp_path / "demo"
    assert (demo / "results.json").exists() and (demo / "ppo" / "curves.png").exists()
    assert "| EPL (env_anc+traj_aug) + RL |" in (demo / "table.md").read_text()
    assert sorted(p.name for p in demo.glob("eval/*/*/gifs/*.gif")) == ["base_0.gif", "base_0.gif", "spatial_0.gif"]


@pytest.mark.slow
def test_the_context_experiment_runs_its_cells_and_a_rerun_runs_none(tmp_path):
    args = [sys.executable, "-m", "era_ros.cli", "experiment", "context", "--out", str(tmp_path / "exp"), "--seeds",
            "0", "--train-episodes", "2", "--train-steps", "4", "--seen-episodes", "1", "--eval-episodes", "1",
            "--max-new-tokens", "32", "--namespaces", "1", "--json"]
    env = {**os.environ, "ERA_HOME": str(tmp_path / "home")}
    first = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=1200, env=env)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    cells = json.loads(first.stdout.strip().splitlines()[-1])["cells"]
    assert len(cells) == 6 and all(c["input_tokens"] > 0 for c in cells.values())
    assert cells["full history"]["input_tokens"] > cells["history 0"]["input_tokens"]
    again = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=120, env=env)
    assert again.returncode == 0 and "cell '" not in again.stdout
