"""Sim + expert + reward through the real graph succeed on a sample of every subset of both suites, on
exactly the episodes where the expert alone succeeds: the ROS loop loses nothing."""
import pytest

from sim_node.cli import run_expert
from era_ros.contract.subsets import SUBSETS
from sim_node.suites import make_simulator
from tests.integration.graph import running_graph

INDICES = (0, 1)


@pytest.mark.parametrize("suite", ["low", "high"])
def test_graph_matches_expert_alone(tmp_path, suite):
    sim = make_simulator(suite, image_size=64)
    alone = {(s, i): run_expert(sim, s, i) for s in SUBSETS for i in INDICES}
    sim.close()
    nodes = [{"name": "sim_node", "executable": "era-expert-node", "parameters": {"suite": suite, "image_size": 64}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    with running_graph(tmp_path, nodes) as client:
        graph = {(s, i): client.run_episode(s, i) for s in SUBSETS for i in INDICES}
    assert {k: (r.success, r.steps) for k, r in graph.items()} == alone
    assert sum(r.success for r in graph.values()) / len(graph) >= 0.95
    assert all(len(r.rewards) == r.steps for r in graph.values())
