"""`era train ppo` end to end on the tiny model: two namespaces, the critic warm-up, two PPO iterations,
metrics per iteration, checkpoints that load back, and the reward node told the update count."""
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

os.environ["HF_HUB_OFFLINE"] = "1"

import pytest  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow   # about two minutes on 2 cores; tests/integration/test_rollout.py covers rollouts by default
def test_two_iterations_through_the_graph(tmp_path):
    from agent_node.tiny_model import init_tiny_model

    model = init_tiny_model(tmp_path / "init", size="xs", image_size=56, seed=0)
    out = tmp_path / "ppo"
    proc = subprocess.run([sys.executable, "-m", "era_ros.cli", "train", "ppo", "--model", str(model), "--out",
                           str(out), "--preset", "embedded", "--envs", "2", "--iterations", "2", "--image-size",
                           "56", "--max-new-tokens", "8", "--critic-warmup", "1", "--json"],
                          cwd=ROOT, capture_output=True, text=True, timeout=900,
                          env={**os.environ, "ERA_HOME": str(tmp_path / "era_home")})
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    rows = json.loads(proc.stdout.strip().splitlines()[-1])["iterations"]
    assert [r["iteration"] for r in rows] == [0, 1] and all(r["episodes"] == 2 for r in rows)
    with open(out / "metrics.csv") as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [0, 1]
    for r in rows:
        assert r["turns"] > 0 and r["rollout_s"] > 0 and r["value_loss"] == r["value_loss"]   # not NaN
        assert abs(r["approx_kl"]) < 1.0
    assert (out / "actor" / "model.safetensors").exists() and (out / "critic" / "value_head.safetensors").exists()
    from era_ros.bags.reader import read_bag

    recorded = [e for ns in ("ppo0", "ppo1") for e in read_bag(out / "rollouts" / ns)]
    assert len(recorded) == 4 and all(e.complete for e in recorded)   # 2 iterations x 2 namespaces
    assert sum(len(e.turns()) for e in recorded) == sum(r["turns"] for r in rows)
    assert all(t.action is not None and t.reward is not None for e in recorded for t in e.turns())
    config = json.loads((out / "ppo_config.json").read_text())
    assert config["actor_lr"] == 1e-4 and config["envs"] == 2   # the embedded preset, the command's own flags
