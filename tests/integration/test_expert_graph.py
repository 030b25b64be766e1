"""The evaluation harness with the scripted expert as the actor, over two graphs at once: it succeeds on a
sample of every subset of both suites, on exactly the episodes where the expert alone succeeds (the ROS
loop and the sharing-out lose nothing), and writes its table, per-episode log and a GIF."""
import json

import pytest
from PIL import Image

from era_ros.contract.subsets import SUBSETS
from sim_node.cli import run_expert
from sim_node.suites import make_simulator
from tests.integration.graph import running_graph
from trainer.evaluation.harness import evaluate

INDICES = (0, 1)


@pytest.mark.parametrize("suite", ["low", "high"])
def test_the_harness_scores_the_expert_as_the_expert_alone_scores(tmp_path, suite, monkeypatch):
    monkeypatch.setenv("ERA_HOME", str(tmp_path / "era_home"))
    sim = make_simulator(suite, image_size=64)
    alone = {(s, i): run_expert(sim, s, i) for s in SUBSETS for i in INDICES}
    sim.close()
    result = evaluate("", suite, list(SUBSETS), len(INDICES), 64, namespace=f"/expert_{suite}", actor="expert",
                      namespaces=2, workdir=tmp_path, out=tmp_path / "eval", gif=1, progress=lambda _: None)
    lines = [json.loads(line) for line in (tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()]
    assert {(e["subset"], e["index"]): (e["success"], e["steps"]) for e in lines} == alone
    assert result["avg"] >= 0.95 and all(len(e["rewards"]) == e["steps"] for e in lines)
    assert all(e["progress"] == 1.0 for e in lines if e["success"])
    assert all(v["unparsable_rate"] == 0 and v["input_tokens"] is None for v in result["subsets"].values())
    assert "| expert |" in (tmp_path / "eval" / "table.md").read_text()
    gifs = sorted((tmp_path / "eval" / "gifs").glob("*.gif"))
    assert [g.name for g in gifs] == sorted(f"{s}_0.gif" for s in SUBSETS)
    with Image.open(gifs[0]) as gif:   # one frame per observation: the reset's and one per step
        assert gif.n_frames == alone[gifs[0].stem.split("_")[0], 0][1] + 1


def test_the_harness_drives_a_graph_started_by_someone_else_and_leaves_it_running(tmp_path, monkeypatch):
    monkeypatch.setenv("ERA_HOME", str(tmp_path / "era_home"))
    sim = make_simulator("low", image_size=64)
    alone = [run_expert(sim, "base", i) for i in INDICES]
    sim.close()
    nodes = [{"name": "sim_node", "executable": "era-expert-node", "parameters": {"suite": "low", "image_size": 64}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    with running_graph(tmp_path, nodes, namespace="/by_hand") as client:   # as a user's `era launch` would
        result = evaluate("", "low", ["base"], len(INDICES), actor="expert", attach=["/by_hand"],
                          out=tmp_path / "eval", progress=lambda _: None)
        after = client.run_episode("base", 0)
    lines = [json.loads(line) for line in (tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()]
    assert [(e["success"], e["steps"]) for e in lines] == alone
    assert result["namespaces"] == 1 and (after.success, after.steps) == alone[0]
    # the harness's episodes ran on that graph, not on one of its own: only the harness reset base/1 there
    assert "reset base/1 " in (tmp_path / "graph_by_hand.log").read_text()
