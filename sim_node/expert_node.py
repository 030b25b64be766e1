"""`era-expert-node`: the simulator with its scripted expert composed into the same process.

The expert answers each observation in the paper's response format with the raw-trajectory thought of
the seed's examples: the first turn formulates the plan (ground-truth visual description, the task, the
numbered remaining plan), later turns say "I am in the middle of the last plan and will continue carrying
it out.", and a turn after a refused action formulates a new plan that cites the refusal, as the seed's
example after "Last action is invalid. Robot is currently holding Plate" does. With the parameter
`mistake_rate` the expert makes such refused mistakes itself (sim_node.perturbed_expert). Its answers
travel over the real `action` topic, so a recorder sees demonstrations exactly as it would see an agent.
"""
from __future__ import annotations

import random
import sys

from era_msgs.msg import Observation as ObservationMsg
from rclpy.node import Node

from era_ros.contract import convert, topics
from era_ros.contract.driver import INVALID_PREFIX
from era_ros.contract.messages import AgentAction
from era_ros.graph.action_resend import RESEND_S, ActionResender
from era_ros.graph.node_runtime import declare_config, run_node
from era_ros.agent_framework.response import format_action, format_response, parse_response, to_agent_action
from sim_node.node import SimNode
from sim_node.perturbed_expert import MistakeConfig, refused_mistake
from sim_node.simulator import ExpertStep

FIRST_STEP = "This is the first step in the episode, I should start by formulating the first plan:"
CONTINUE = ("Based on the interaction history and current observation, I am in the middle of the last plan "
            "and will continue carrying it out.")
REPLAN = ("Based on the interaction history and current observation, I have completed the previous plan and can "
          "now formulate a new plan:")


def raw_trajectory_thought(step: int, instruction: str, visual_description: str, plan: list[str],
                           refused: tuple[str, str] | None = None) -> str:
    """``refused``: (the last action's text, the refusal's reason) when the environment refused it."""
    if step > 0 and refused is None:
        return CONTINUE
    numbered = " ".join(f"{i}. {a}" for i, a in enumerate(plan, start=1))
    head, why = (FIRST_STEP, "") if refused is None else (REPLAN, f"The last action {refused[0]} was invalid: "
                                                                  f"{refused[1]}. ")
    return (f"{head} visual_description: {visual_description} reasoning_and_reflection: {why}To complete the "
            f"task '{instruction}', I will follow a plan of {len(plan)} actions. language_plan: {numbered}")


def expert_response(step: int, instruction: str, visual_description: str, expert: ExpertStep,
                    action: AgentAction | None = None, refused: tuple[str, str] | None = None) -> str:
    """The response for the expert's plan; ``action`` replaces the plan's first action (a mistake)."""
    thought = raw_trajectory_thought(step, instruction, visual_description, expert.plan, refused)
    return format_response(thought, format_action(action or expert.action))


class ExpertNode(Node):
    def __init__(self, sim_node: SimNode):
        # Global remaps (`-r __node:=sim_node` from a launcher) are meant for the sim node; the expert keeps
        # its own name and follows the sim node's namespace.
        super().__init__("expert_node", namespace=sim_node.get_namespace(), use_global_arguments=False)
        self.sim_node = sim_node
        self.mistakes = declare_config(sim_node, MistakeConfig)   # set with the sim node's parameters
        self.rng = random.Random()
        self.answered: tuple[str, int] | None = None
        self.sent = ""      # the text of the last action sent, which a refusal's repair cites
        self.pub = ActionResender(self, self.create_publisher(topics.message_types()[topics.ACTION], topics.ACTION,
                                                             topics.QOS[topics.ACTION]), RESEND_S)
        self.create_subscription(ObservationMsg, topics.OBSERVATION, self.on_observation, topics.QOS[topics.OBSERVATION])

    def on_observation(self, msg: ObservationMsg) -> None:
        self.pub.observed(msg.episode_id, msg.step)
        sim = self.sim_node.driver
        if msg.done or self.answered == (msg.episode_id, msg.step) or sim.info is None \
                or msg.episode_id != sim.info.episode_id or msg.step != sim.step_count:
            return
        try:
            step = sim.expert()
        except RuntimeError as exc:
            self.get_logger().error(f"{msg.episode_id}/{msg.step}: expert has no action: {exc}")
            return
        if msg.step == 0:   # the same mistakes in every run of an episode
            self.rng.seed(f"{self.mistakes.mistake_seed}/{msg.episode_id}")
        refused = None
        if msg.step > 0 and not msg.last_action_valid:
            refused = (self.sent, msg.feedback.removeprefix(INVALID_PREFIX).strip().rstrip("."))
        # a turn that repairs a refusal is never a mistake itself: each error is followed by its repair
        mistake = refused_mistake(sim, step, self.rng) \
            if self.rng.random() < self.mistakes.mistake_rate and refused is None else None
        text = expert_response(msg.step, msg.instruction, sim.sim_state().visual_description, step, mistake, refused)
        action = to_agent_action(parse_response(text, msg.level, sim.skills()), msg.episode_id, msg.step, text)
        self.answered, self.sent = (msg.episode_id, msg.step), format_action(mistake or step.action)
        self.pub.publish(convert.action_to_msg(action, self.get_clock().now().to_msg()))


def main(args=None):
    def make():
        sim = SimNode("sim_node")
        return [sim, ExpertNode(sim)]

    return run_node(make, args, "era-expert-node", __doc__)


if __name__ == "__main__":
    sys.exit(main())
