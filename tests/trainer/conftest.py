"""Bags recorded through the real graph, once per session: the expert node (sim + scripted expert) and
the reward node run as separate processes over DDS, and the lead's Recorder node writes every topic of the
namespace to an MCAP bag from this process, as `era record` would."""
from __future__ import annotations

import time

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from era_ros.graph.runner import running_graph
from era_ros.bags.recorder import Recorder
from era_ros.graph.spin_thread import SpinThread

EPISODES = {"low": [("base", 0), ("base", 1)], "high": [("base", 0), ("base", 1)]}


def record_expert_episodes(workdir, level: str, episodes) -> object:
    namespace = f"/rec_{level}"
    bag = workdir / f"{level}_bag"
    nodes = [{"name": "sim_node", "executable": "era-expert-node", "parameters": {"suite": level, "image_size": 64}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    with running_graph(nodes, namespace, workdir=workdir / level, env={"ERA_HOME": str(workdir / "era_home")}) as client:
        writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        recorder = Recorder(writer, namespace, None)
        spinner = SpinThread(recorder, name="recorder")
        try:
            deadline = time.monotonic() + 20
            while recorder.count_publishers(f"{namespace}/observation") == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.5)          # let the recorder's subscriptions match the publishers
            for subset, index in episodes:
                result = client.run_episode(subset, index)
                assert result.success, result
            time.sleep(0.5)          # the last reward and sim state reach the recorder
        finally:
            spinner.close()
            writer.close()
    return bag


@pytest.fixture(scope="session")
def recorded_bags(tmp_path_factory):
    """{'low': bag, 'high': bag}, two successful expert episodes each, 64 px frames."""
    root = tmp_path_factory.mktemp("recorded")
    return {level: record_expert_episodes(root, level, eps) for level, eps in EPISODES.items()}
