"""`era dataset stats`: the paper's dataset-statistics table from bags, the shipped sample bags and a set
with damaged ones among them (each named, the others still counted)."""
import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

from era_ros.bags.reader import read_bag
from era_ros.contract.messages import HIGH, LOW
from trainer.commands.dataset import register
from trainer.epl.datasets import load_episodes
from trainer.epl.priors.env_anchored import ABSOLUTE, COMBINED, MASKED_ACTION, RELATIVE, REORDERING
from trainer.epl.sample import ENV_ANCHORED, RAW, TRAJ_AUG

ROOT = Path(__file__).resolve().parents[3]
BAGS = {"low": ROOT / "bags" / "sample_low", "high": ROOT / "bags" / "sample_high"}


def test_dataset_stats_on_the_sample_bags():
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "dataset", "stats", *map(str, BAGS.values()), "--json"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    text = json.dumps(stats)
    assert "raw" in text.lower() and "traj" in text.lower()


def test_corrupt_bag_is_named_and_the_others_still_load(recorded_bags, tmp_path, capsys):
    truncated = tmp_path / "truncated"
    shutil.copytree(recorded_bags[LOW], truncated)
    mcap = next(truncated.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    garbage = tmp_path / "garbage"
    shutil.copytree(recorded_bags[HIGH], garbage)
    next(garbage.glob("*.mcap")).write_bytes(b"not a bag at all" * 64)
    errors = []
    episodes = load_episodes([truncated, recorded_bags[HIGH], garbage], errors)
    assert {e.episode_id for e in episodes} == {e.episode_id for e in read_bag(recorded_bags[HIGH])}
    assert len(errors) == 2 and str(truncated) in errors[0] and str(garbage) in errors[1]

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["dataset", "stats", str(recorded_bags[LOW]), str(garbage), str(recorded_bags[HIGH]), "--json"])
    assert args.func(args) == 0
    out = capsys.readouterr()
    assert str(garbage) in out.err
    data = json.loads(out.out.strip().splitlines()[-1])
    assert data["tokens"].startswith("approximate") and data["episodes"] == 4
    rows = {(r["level"], r["prior"], r["dataset"]): r for r in data["rows"]}
    assert rows[HIGH, RAW, ""]["traj"] == 2 and rows[LOW, TRAJ_AUG, ""]["traj"] == 2
    assert rows[LOW, RAW, ""]["samples"] == sum(len(e.turns()) for e in read_bag(recorded_bags[LOW]))
    assert {k[2] for k in rows if k[1] == ENV_ANCHORED} == {MASKED_ACTION, REORDERING, ABSOLUTE, RELATIVE, COMBINED}
    assert rows[LOW, ENV_ANCHORED, COMBINED]["avg_tokens"] == 1.0
    assert "Avg. Token Len." in out.out and "Masked Action Modeling" in out.out
