"""Under torchrun the PPO update is data-parallel: two processes, each holding half of a mini-batch, take
the same step as one process holding all of it (the per-turn and the batch-wide token mean alike)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

WORKER = Path(__file__).with_name("ppo_update_worker.py")
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    from agent_node.tiny_model import init_tiny_model

    return init_tiny_model(tmp_path_factory.mktemp("dp") / "xs", size="xs", image_size=56, seed=0)


def run(cmd, out):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    return load_file(str(out))


@pytest.mark.parametrize("mean", ["turn_mean", pytest.param("token_mean", marks=pytest.mark.slow)])
def test_two_processes_take_the_step_of_the_whole_mini_batch(model, tmp_path, mean):
    one = run([sys.executable, str(WORKER), str(model), str(tmp_path / "one.safetensors"), mean],
              tmp_path / "one.safetensors")
    two = run([str(BIN / "torchrun"), "--standalone", "--nproc_per_node", "2", str(WORKER), str(model),
               str(tmp_path / "two.safetensors"), mean], tmp_path / "two.safetensors")
    assert one["actor_moved"].float().mean() > 0.5, "the update left most of the actor as it was"
    assert one.keys() == two.keys()
    for key in one:
        torch.testing.assert_close(two[key], one[key], rtol=1e-5, atol=1e-6, msg=key)
