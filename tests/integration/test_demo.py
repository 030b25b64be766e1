"""The whole `era demo` pipeline at toy scale: collect through the graph, EPL from the bag, evaluate both
models through the graph. Slow (a few minutes on 2 cores): `make test-slow`."""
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
                          "--eval-episodes", "1", "--eval-subsets", "base", "spatial",
                          "--size", "xs", "--train-steps", "4", "--max-new-tokens", "32", "--workdir",
                          str(tmp_path / "demo"), "--json"], cwd=ROOT, capture_output=True, text=True, timeout=900,
                         env={**os.environ, "ERA_HOME": str(tmp_path / "home")})
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["collect"]["subsets"]["base"]["success"] == 3
    assert result["epl"]["raw"]["steps"] == 4
    assert set(result["eval"]) == {"untrained", "EPL (raw)"}
    for runs in result["eval"].values():
        assert runs["seen"]["split"] == "train" and set(runs["seen"]["subsets"]) == {"base"}
        assert runs["eval"]["split"] == "eval" and set(runs["eval"]["subsets"]) == {"base", "spatial"}
    assert (tmp_path / "demo" / "results.json").exists()
