"""`era-expert-node`: the simulator with its scripted expert composed into the same process.

The expert answers each observation in the paper's response format with the raw-trajectory thought of
the seed's examples: the first turn formulates the plan (ground-truth visual description, the task, the
numbered remaining plan), later turns say "I am in the middle of the last plan and will continue carrying
it out." Its answers travel over the real `action` topic, so a recorder sees demonstrations exactly as
it would see an agent.
"""
from __future__ import annotations

import sys

from era_msgs.msg import Observation as ObservationMsg
from rclpy.node import Node

from era_ros.contract import convert, topics
from era_ros.contract.messages import KIND_SKILL
from era_ros.graph.node_runtime import run_node
from era_ros.agent_framework.response import format_response, format_skill_action, format_vector_action, parse_response, to_agent_action
from sim_node.node import SimNode
from sim_node.simulator import ExpertStep

FIRST_STEP = "This is the first step in the episode, I should start by formulating the first plan:"
CONTINUE = ("Based on the interaction history and current observation, I am in the middle of the last plan "
            "and will continue carrying it out.")


def raw_trajectory_thought(step: int, instruction: str, visual_description: str, plan: list[str]) -> str:
    if step > 0:
        return CONTINUE
    numbered = " ".join(f"{i}. {a}" for i, a in enumerate(plan, start=1))
    return (f"{FIRST_STEP} visual_description: {visual_description} reasoning_and_reflection: To complete the "
            f"task '{instruction}', I will follow a plan of {len(plan)} actions. language_plan: {numbered}")


def expert_response(step: int, instruction: str, visual_description: str, expert: ExpertStep) -> str:
    a = expert.action
    action_text = format_skill_action(a.skill_id, a.skill_name) if a.kind == KIND_SKILL else format_vector_action(a.vector)
    return format_response(raw_trajectory_thought(step, instruction, visual_description, expert.plan), action_text)


class ExpertNode(Node):
    def __init__(self, sim_node: SimNode):
        # Global remaps (`-r __node:=sim_node` from a launcher) are meant for the sim node; the expert keeps
        # its own name and follows the sim node's namespace.
        super().__init__("expert_node", namespace=sim_node.get_namespace(), use_global_arguments=False)
        self.sim_node = sim_node
        self.answered: tuple[str, int] | None = None
        self.pub = self.create_publisher(topics.message_types()[topics.ACTION], topics.ACTION, topics.QOS[topics.ACTION])
        self.create_subscription(ObservationMsg, topics.OBSERVATION, self.on_observation, topics.QOS[topics.OBSERVATION])

    def on_observation(self, msg: ObservationMsg) -> None:
        sim = self.sim_node.driver
        if msg.done or self.answered == (msg.episode_id, msg.step) or sim.info is None \
                or msg.episode_id != sim.info.episode_id or msg.step != sim.step_count:
            return
        try:
            step = sim.expert()
        except RuntimeError as exc:
            self.get_logger().error(f"{msg.episode_id}/{msg.step}: expert has no action: {exc}")
            return
        text = expert_response(msg.step, msg.instruction, sim.sim_state().visual_description, step)
        action = to_agent_action(parse_response(text, msg.level, sim.skills()), msg.episode_id, msg.step, text)
        self.answered = (msg.episode_id, msg.step)
        self.pub.publish(convert.action_to_msg(action, self.get_clock().now().to_msg()))


def main(args=None):
    def make():
        sim = SimNode("sim_node")
        return [sim, ExpertNode(sim)]

    return run_node(make, args, "era-expert-node", __doc__)


if __name__ == "__main__":
    sys.exit(main())
