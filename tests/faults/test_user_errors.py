"""A user's mistake, for every `era` verb and node: a bad count, an unknown subset, a broken or missing model
folder, a junk file. Each ends with one line naming the bad value and exit code 2, checked before a graph
starts (no verb here starts one), and never with a traceback. The verbs run in this process through the
`era` entry point's own main(); the nodes run as their programs."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from era_ros.cli.main import main

BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("mistakes")
    (root / "junk.mcap").write_text("junk")
    (root / "broken").mkdir()
    (root / "broken" / "config.json").write_text("{}")            # a model folder without its weights
    (root / "junkbag").mkdir()
    (root / "junkbag" / "metadata.yaml").write_text("x")
    (root / "bad.yaml").write_text("nodes: [1")
    (root / "replay.json").write_text(json.dumps({"suite": "low"}))
    return {"root": root, "junk": root / "junk.mcap", "broken": root / "broken", "junkbag": root / "junkbag",
            "missing": root / "nonexistent", "graph": root / "bad.yaml", "replay": root / "replay.json"}


VERBS = [
    ("collect --suite low --subsets nosuch --episodes 1 -o {root}/c1", "unknown subset 'nosuch'"),
    ("collect --suite low --episodes -3 -o {root}/c2", "must be at least 1, got -3"),
    ("collect --suite low --episodes 1 --first-index -1 -o {root}/c3", "must be at least 0, got -1"),
    ("eval --model {broken} --episodes 1", "model.safetensors: missing"),
    ("eval --model {missing} --episodes 1", "no config.json"),
    ("eval --subsets nosuch --episodes 1", "unknown subset 'nosuch'"),
    ("eval --episodes 0", "must be at least 1, got 0"),
    ("eval --split eval --first-index 49 --episodes 2", "out of range for split eval"),
    ("bag info {junk}", "cannot read bag"),
    ("bag info {missing}", "cannot read bag"),
    ("bag recover {junkbag}", "no .mcap or .db3 file"),
    ("replay {junkbag}", "cannot replay"),
    ("train epl --data {junk} --model {broken} --out {root}/o1", "not JSON"),
    ("train epl --bags {missing} --model {broken} --out {root}/o2 --curriculum raw", "needs prior"),
    ("train ppo --model {broken} --out {root}/o3", "model.safetensors: missing"),
    ("train ppo --model {missing} --out {root}/o4", "no config.json"),
    ("train ppo --model {broken} --out {root}/o5 --subsets nosuch", "unknown subset 'nosuch'"),
    ("train ppo --model {broken} --out {root}/o5b --resume", "model.safetensors: missing"),
    ("train reading --model {broken} --out {root}/o6 --kinds nosuch", "nosuch"),
    ("dataset stats {missing}", "no episode could be read"),
    ("dataset build {junk} -o {root}/o7.jsonl", "no episode could be read"),
    ("experiment nosuch --out {root}/o8", "unknown experiment 'nosuch'"),
    ("demo --model {broken} --workdir {root}/o9", "model.safetensors: missing"),
    ("model generate {missing}", "not found"),
    ("model init {root}/o10 --size nosuch", "unknown size 'nosuch'"),
    ("launch {graph}", "cannot read graph file"),
    ("sim experts --episodes -1", "must be at least 1, got -1"),
    ("sim plans -o {root}/o11.jsonl --episodes -2", "must be at least 1, got -2"),
    ("bench eval --model {broken}", "model.safetensors: missing"),
    ("bench rollout --model {broken} --envs 1", "model.safetensors: missing"),
    ("bench sim --replay {replay}", "not a replay file"),
    ("record -o {junkbag}", "already exists"),
]


@pytest.mark.parametrize("command, says", VERBS, ids=[c.split(" {")[0].split(" -")[0] + f" [{i}]"
                                                       for i, (c, _) in enumerate(VERBS)])
def test_a_mistake_given_to_a_verb_is_one_line_and_exit_code_2(files, capsys, command, says):
    argv = command.format(**files).split()
    try:
        code = main(argv)
    except SystemExit as exc:   # argparse's own refusal of a flag's value
        code = exc.code
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if "error:" in line]
    assert code == 2 and len(errors) == 1 and says in errors[0], err
    assert "Traceback" not in err


@pytest.mark.parametrize("node, params, says", [
    ("era-sim-node", ["suite:=nosuch"], "suite must be 'low' or 'high'"),
    ("era-sim-node", ["image_size:=-5"], "image_size must be at least 8"),
    ("era-reward-node", ["use_subgoal:=maybe"], "use_subgoal"),
    ("era-agent-node", ["policy.model:=/nonexistent/model"], "not found"),
])
def test_a_node_given_a_bad_parameter_says_so_in_one_line_and_exits_2(node, params, says):
    out = subprocess.run([str(BIN / node), "--ros-args", *[a for p in params for a in ("-p", p)]],
                         capture_output=True, text=True, timeout=120)
    errors = [line for line in (out.stdout + out.stderr).splitlines() if "error:" in line]
    assert out.returncode == 2 and len(errors) == 1 and says in errors[0], out.stdout + out.stderr
    assert "Traceback" not in out.stdout + out.stderr
