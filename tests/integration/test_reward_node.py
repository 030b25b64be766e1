"""The reward node, as a separate process, publishes exactly the hand-computed rewards of the episodes in
tests/era_ros/agent_framework/test_reward.py when a driver's sim states and an agent's actions reach it over DDS."""
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
import rclpy
from era_msgs.msg import Reward as RewardMsg
from rclpy.executors import SingleThreadedExecutor

from era_ros.contract import convert, topics
from tests.era_ros.agent_framework.test_reward import HIGH_EPISODE, LOW_EPISODE, F, high_state, low_state

NS = "/reward_test"


@pytest.fixture(scope="module")
def graph():
    exe = str(Path(sys.executable).with_name("era-reward-node"))
    proc = subprocess.Popen([exe, "--ros-args", "-r", f"__ns:={NS}"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node("reward_test_driver", namespace=NS)
    types = topics.message_types()
    pubs = {t: node.create_publisher(types[t], t, topics.QOS[t]) for t in (topics.SIM_STATE, topics.ACTION)}
    rewards = []
    node.create_subscription(RewardMsg, topics.REWARD, rewards.append, topics.READER_QOS[topics.REWARD])
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 60
    while node.count_subscribers(f"{NS}/{topics.SIM_STATE}") == 0 or node.count_publishers(f"{NS}/{topics.REWARD}") == 0:
        assert time.monotonic() < deadline, "reward node did not come up"
        executor.spin_once(timeout_sec=0.1)
    yield node, pubs, rewards, executor
    node.destroy_node()
    rclpy.shutdown()
    proc.terminate()
    try:
        assert proc.wait(timeout=60) == 0
    finally:
        proc.kill()


def play(graph, episode_id, initial, episode):
    """Publish like a driver (state, then next state after each action) and collect the rewards."""
    node, pubs, rewards, executor = graph
    rewards.clear()
    pubs[topics.SIM_STATE].publish(convert.sim_state_to_msg(replace(initial, episode_id=episode_id)))
    for act, state, *_ in episode:
        pubs[topics.ACTION].publish(convert.action_to_msg(replace(act, episode_id=episode_id)))
        pubs[topics.SIM_STATE].publish(convert.sim_state_to_msg(replace(state, episode_id=episode_id)))
    deadline = time.monotonic() + 30
    while len(rewards) < len(episode) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return [convert.msg_to_reward(r) for r in rewards]


@pytest.mark.parametrize("name, initial, episode", [
    ("high", high_state(0, [F, F, F]), HIGH_EPISODE),
    ("low", low_state(0, (0.30, 0.00, 1.20)), LOW_EPISODE),
])
def test_published_rewards_match_hand_computation(graph, name, initial, episode):
    got = play(graph, f"node-{name}", initial, episode)
    assert [(r.step, r.success, r.subgoal, r.behavior) for r in got] == \
        [(i, *row[2:]) for i, row in enumerate(episode)]
    assert all(r.total == r.success + r.subgoal + r.behavior for r in got)
    assert [r.done for r in got] == [row[1].done for row in episode]
