"""The sample bags shipped in bags/ (recorded with `era collect` through the graph) stay readable and
yield every prior dataset, so the demo and the docs' examples keep working from a fresh clone."""
from pathlib import Path

import pytest

from era_ros.bags.reader import read_bag
from trainer.epl.datasets import build_prior

ROOT = Path(__file__).resolve().parents[3]
BAGS = {"low": ROOT / "bags" / "sample_low", "high": ROOT / "bags" / "sample_high"}


@pytest.mark.parametrize("level", ["low", "high"])
def test_sample_bag_episodes_are_complete_expert_successes(level):
    episodes = read_bag(BAGS[level])
    assert episodes and all(e.complete and e.success and e.task.level == level for e in episodes)
    for prior in ("raw", "traj_aug", "env_anchored"):
        samples = build_prior(prior, episodes)
        assert samples and all(s.level == level and s.response for s in samples), prior
