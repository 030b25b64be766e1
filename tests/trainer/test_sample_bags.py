"""The sample bags shipped in bags/ (recorded with `era collect` through the graph) stay readable and
yield every prior dataset, so the demo and the docs' examples keep working from a fresh clone."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from era_ros.bags.reader import read_bag
from trainer.datasets import build_prior

ROOT = Path(__file__).resolve().parents[2]
BAGS = {"low": ROOT / "bags" / "sample_low", "high": ROOT / "bags" / "sample_high"}


@pytest.mark.parametrize("level", ["low", "high"])
def test_sample_bag_episodes_are_complete_expert_successes(level):
    episodes = read_bag(BAGS[level])
    assert episodes and all(e.complete and e.success and e.task.level == level for e in episodes)
    for prior in ("raw", "traj_aug", "env_anchored"):
        samples = build_prior(prior, episodes)
        assert samples and all(s.level == level and s.response for s in samples), prior


def test_dataset_stats_on_the_sample_bags():
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "dataset", "stats", *map(str, BAGS.values()), "--json"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    text = json.dumps(stats)
    assert "raw" in text.lower() and "traj" in text.lower()
