"""Bad files handed to the system: each gets one line naming the file and what is wrong, exit code 2,
and nothing half-written. (A graph file naming a missing executable: tests/era_ros/graph/test_launch.py;
malformed external-prior and plan rows: tests/trainer/epl/priors/; sample files:
tests/trainer/epl/test_sample.py.)"""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from agent_node.tiny_model import init_tiny_model

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def good_model(tmp_path_factory):
    return init_tiny_model(tmp_path_factory.mktemp("model") / "xs", size="xs")


def damaged(good: Path, tmp_path: Path, how: str) -> Path:
    folder = tmp_path / how
    shutil.copytree(good, folder)
    weights = folder / "model.safetensors"
    if how == "truncated":
        weights.write_bytes(weights.read_bytes()[: weights.stat().st_size // 2])
    elif how == "missing":
        weights.unlink()
    elif how == "pickled":
        weights.rename(folder / "pytorch_model.bin")
    return folder


def one_error_line(out: subprocess.CompletedProcess) -> str:
    errors = [line for line in out.stderr.splitlines() if "error:" in line]
    assert out.returncode == 2 and len(errors) == 1 and "Traceback" not in out.stderr, out.stderr[-2000:]
    return errors[0]


@pytest.mark.parametrize("how, says", [("truncated", "truncated or not a safetensors file"),
                                       ("missing", "model.safetensors: missing"),
                                       ("pickled", "only pickled weights pytorch_model.bin")])
def test_a_damaged_checkpoint_is_named_by_the_agent_node_and_by_epl(good_model, tmp_path, how, says):
    folder = damaged(good_model, tmp_path, how)
    agent = subprocess.run([str(BIN / "era-agent-node"), "--ros-args", "-p", f"policy.model:={folder}"],
                           capture_output=True, text=True, timeout=120)
    line = one_error_line(agent)
    assert str(folder) in line and says in line
    if how != "truncated":
        return   # the trainer loads through the same check: once is enough
    out = tmp_path / "epl_out"
    epl = subprocess.run([sys.executable, "-m", "era_ros.cli", "train", "epl", "--bags", str(REPO / "bags" / "sample_low"),
                          "--curriculum", "raw", "--model", str(folder), "--out", str(out), "--max-steps", "1"],
                         capture_output=True, text=True, timeout=300)
    assert says in one_error_line(epl) and not (out / "config.json").exists()


@pytest.mark.parametrize("params, says", [
    ("low_succes: 5.0", "unknown parameter low_succes for node 'reward_node'"),
    ("low_success: lots", "Trying to set parameter 'low_success' to 'lots'"),
])
def test_a_bad_params_file_is_refused_naming_the_file_and_the_parameter(tmp_path, params, says):
    path = tmp_path / "params.yaml"
    path.write_text(f"reward_node:\n  ros__parameters:\n    {params}\n")
    out = subprocess.run([str(BIN / "era-reward-node"), "--params-file", str(path)], capture_output=True, text=True,
                         timeout=60)
    line = one_error_line(out)
    assert says in line and str(path) in line
