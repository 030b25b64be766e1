"""The reward node: turns the driver's ground truth into ERA's process-level reward, turn by turn.

It pairs the action of step t with the sim state before it (step t: what the agent looked at, which its
visual description is judged against) and the one after it (step t+1: success and subgoals), so it works
whatever order DDS delivers the two topics in. The reward itself is era_ros.agent_framework.reward, free of ROS.
"""
from __future__ import annotations

import sys

from era_msgs.msg import AgentAction as AgentActionMsg
from era_msgs.msg import SimState as SimStateMsg
from rclpy.node import Node
from std_msgs.msg import UInt32

from era_ros.contract import convert, topics
from era_ros.graph.node_runtime import declare_config, run_node
from era_ros.agent_framework.reward import RewardConfig, RewardTracker


class RewardNode(Node):
    def __init__(self):
        super().__init__("reward_node")
        self.config = declare_config(self, RewardConfig)
        self.tracker = RewardTracker(self.config)
        self.training_step = 0
        self.episode = ""
        self.rewarded: set[int] = set()   # steps of this episode whose reward went out
        self.last_step = 0                # the highest sim-state step of this episode seen
        self.states: dict[tuple[str, int], object] = {}
        self.actions: dict[tuple[str, int], object] = {}
        self.done: set[str] = set()
        self.started: set[str] = set()    # episodes whose first sim state arrived
        self.pub = self.create_publisher(topics.message_types()[topics.REWARD], topics.REWARD, topics.QOS[topics.REWARD])
        self.create_subscription(SimStateMsg, topics.SIM_STATE, self.on_state, topics.READER_QOS[topics.SIM_STATE])
        self.create_subscription(AgentActionMsg, topics.ACTION, self.on_action, topics.READER_QOS[topics.ACTION])
        self.create_subscription(UInt32, topics.TRAINING_STEP, self.on_training_step,
                                 topics.reader_qos(topics.LATCHED_QOS))

    def on_training_step(self, msg: UInt32) -> None:
        self.training_step = int(msg.data)

    def on_state(self, msg: SimStateMsg) -> None:
        state = convert.msg_to_sim_state(msg)
        if state.step == 0:
            self.start_episode(state)
        self.states[(state.episode_id, state.step)] = state
        if state.episode_id == self.episode:
            self.last_step = max(self.last_step, state.step)
        self.try_reward(state.episode_id, state.step - 1)

    def on_action(self, msg: AgentActionMsg) -> None:
        action = convert.msg_to_action(msg)
        self.actions.setdefault((action.episode_id, action.step), action)
        self.try_reward(action.episode_id, action.step)

    def start_episode(self, initial) -> None:
        missing = [t for t in range(self.last_step) if t not in self.rewarded]
        if self.rewarded and missing:   # said once, so a lost reward is named instead of only timed out on
            self.get_logger().warning(f"episode {self.episode} ended with no reward for steps {missing}: their "
                                      f"action or a sim state never arrived (or it was reset mid-turn)")
        self.rewarded, self.last_step = set(), 0
        self.tracker.reset(initial, self.training_step)
        self.episode = initial.episode_id
        self.started.add(initial.episode_id)
        # Only what belongs to episodes already over goes: a node that joins late gets the latched backlogs
        # of two topics in no order between them, so a later episode's actions can come before this one's states.
        over = self.started - {initial.episode_id}
        self.states = {k: v for k, v in self.states.items() if k[0] not in over}
        self.actions = {k: v for k, v in self.actions.items() if k[0] not in over}

    def try_reward(self, episode: str, step: int) -> None:
        """Publish the reward of `step` once its action and both surrounding states are here."""
        key = (episode, step)
        if episode != self.episode or step < 0 or episode in self.done:
            return
        prev, cur, action = self.states.get(key), self.states.get((episode, step + 1)), self.actions.get(key)
        if prev is None or cur is None or action is None:
            return
        reward = self.tracker.step(prev, cur, action)
        self.pub.publish(convert.reward_to_msg(reward, self.get_clock().now().to_msg()))
        del self.states[key], self.actions[key]
        self.rewarded.add(step)
        if reward.done:
            self.done.add(episode)
        self.get_logger().debug(f"{episode}/{step}: r={reward.total:+.2f} ({reward.detail})")


def main(args=None):
    return run_node(RewardNode, args, "era-reward-node", __doc__)


if __name__ == "__main__":
    sys.exit(main())
