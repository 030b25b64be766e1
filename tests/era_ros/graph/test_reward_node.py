"""The reward node pairs each action with the sim states around it in whatever order the two topics deliver
them. A node that starts late (a restart mid-run) gets both latched backlogs at once, with no order between
the topics, so a later episode's actions can come before an earlier episode's states."""
import time
from pathlib import Path

import rclpy
from era_msgs.msg import Reward
from rclpy.executors import SingleThreadedExecutor

from era_ros.bags.reader import read_bag
from era_ros.contract import convert, topics
from era_ros.graph.reward_node import RewardNode

ROOT = Path(__file__).resolve().parents[3]


def published_rewards(ns: str, deliveries: list[tuple[str, object]], expected: int) -> dict[tuple[str, int], float]:
    """Hand a fresh reward node in `ns` these (topic, message) pairs in this order, as its subscriptions would;
    the rewards it publishes by (episode, step), once `expected` of them have arrived or 10 s have passed."""
    rclpy.init(args=["--ros-args", "-r", f"__ns:={ns}"])
    try:
        node, listener = RewardNode(), rclpy.create_node("reward_listener")
        got: dict[tuple[str, int], float] = {}
        listener.create_subscription(Reward, topics.REWARD, lambda m: got.__setitem__((m.episode_id, m.step), m.total),
                                     topics.READER_QOS[topics.REWARD])
        handlers = {topics.SIM_STATE: node.on_state, topics.ACTION: node.on_action}
        for topic, msg in deliveries:
            handlers[topic](msg)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.add_node(listener)
        end = time.monotonic() + 10
        while len(got) < expected and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        executor.shutdown()
        node.destroy_node()
        listener.destroy_node()
        return got
    finally:
        rclpy.shutdown()


def test_a_late_joiner_rewards_every_turn_when_a_later_episodes_actions_come_before_the_states():
    episodes = [e for e in read_bag(ROOT / "bags" / "sample_low") if e.complete][:2]
    assert len(episodes) == 2 and all(sorted(e.states) == list(range(len(e.actions) + 1)) for e in episodes)

    def state(e, t):
        return topics.SIM_STATE, convert.sim_state_to_msg(e.states[t])

    def action(e, t):
        return topics.ACTION, convert.action_to_msg(e.actions[t])

    live = []   # as a running graph delivers them: a state, the action taken in it, the state after it
    for e in episodes:
        live += [state(e, 0)] + [m for t in sorted(e.actions) for m in (action(e, t), state(e, t + 1))]
    # A late joiner's worst case: every action of both episodes before the first sim state.
    late = [action(e, t) for e in episodes for t in sorted(e.actions)]
    late += [state(e, t) for e in episodes for t in sorted(e.states)]
    recorded = {(e.episode_id, t): r.total for e in episodes for t, r in e.rewards.items()}   # sent while recording
    assert len(recorded) == sum(len(e.actions) for e in episodes)
    assert published_rewards("/t_pairing_live", live, len(recorded)) == recorded
    assert published_rewards("/t_pairing_late", late, len(recorded)) == recorded
