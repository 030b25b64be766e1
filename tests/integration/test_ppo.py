"""`era train ppo` end to end on the tiny model: two namespaces, the critic warm-up, PPO iterations with
their metrics, checkpoints that load back, rollout bags, and a resumed run that continues bit for bit."""
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.trainer.run.test_tensorboard_log import read_scalars

ROOT = Path(__file__).resolve().parents[2]
TIMING = ("turns_per_s", "rollout_s", "update_s")


def ppo(model, out, home, *extra):
    proc = subprocess.run([sys.executable, "-m", "era_ros.cli", "train", "ppo", "--model", str(model), "--out",
                           str(out), "--preset", "embedded", "--envs", "2", "--image-size", "56",
                           "--max-new-tokens", "8", "--critic-warmup", "1", "--json", *extra],
                          cwd=ROOT, capture_output=True, text=True, timeout=900, env={**os.environ, "ERA_HOME": str(home)})
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])["iterations"]


@pytest.mark.slow   # about five minutes on 2 cores; tests/integration/test_rollout.py covers rollouts by default
def test_iterations_checkpoints_bags_and_exact_resume(tmp_path):
    from agent_node.tiny_model import init_tiny_model
    from era_ros.bags.reader import read_bag

    model = init_tiny_model(tmp_path / "init", size="xs", image_size=56, seed=0)
    home = tmp_path / "era_home"
    rows = ppo(model, tmp_path / "whole", home, "--iterations", "2")
    assert [r["iteration"] for r in rows] == [0, 1] and all(r["episodes"] == 2 for r in rows)
    with open(tmp_path / "whole" / "metrics.csv") as f:
        assert [int(r["iteration"]) for r in csv.DictReader(f)] == [0, 1]
    logged = [json.loads(line) for line in (tmp_path / "whole" / "episodes.jsonl").read_text().splitlines()]
    assert [x["iteration"] for x in logged] == [0, 0, 1, 1]
    assert sum(x["turns"] for x in logged) == sum(r["turns"] for r in rows)
    for r in rows:
        assert r["turns"] > 0 and r["rollout_s"] > 0 and r["value_loss"] == r["value_loss"]   # not NaN
    assert rows[0]["actor_steps"] == 0 and rows[1]["actor_steps"] > 0     # the warm-up rollout trains the critic only
    assert abs(rows[1]["approx_kl"]) < 1.0
    checkpoint = tmp_path / "whole" / "checkpoint"
    assert (checkpoint / "actor" / "model.safetensors").exists() and (checkpoint / "critic" / "value_head.safetensors").exists()
    config = json.loads((tmp_path / "whole" / "ppo_config.json").read_text())
    assert config["actor_lr"] == 1e-4 and config["envs"] == 2   # the embedded preset, the command's own flags

    recorded = [e for ns in ("ppo0", "ppo1") for e in read_bag(tmp_path / "whole" / "rollouts" / f"{ns}_from0")]
    assert len(recorded) == 4 and all(e.complete for e in recorded)   # 2 iterations x 2 namespaces
    assert sum(len(e.turns()) for e in recorded) == sum(r["turns"] for r in rows)
    assert all(t.action is not None and t.reward is not None for e in recorded for t in e.turns())

    ppo(model, tmp_path / "split", home, "--iterations", "1", "--logger", "csv,tensorboard")
    resumed = ppo(model, tmp_path / "split", home, "--iterations", "2", "--resume", "--logger", "csv,tensorboard")
    assert [r["iteration"] for r in resumed] == [0, 1]
    events = read_scalars(tmp_path / "split")   # the resumed run's event file joins the first one's
    assert [step for step, _ in events["mean_return"]] == [1, 2]
    assert [v for _, v in events["mean_return"]] == pytest.approx([r["mean_return"] for r in resumed], rel=1e-6)
    assert {k: v for k, v in resumed[1].items() if k not in TIMING} == {k: v for k, v in rows[1].items() if k not in TIMING}
