"""The agent's ROS node: answers every observation of its namespace with the VLM's parsed action.

A thin shell over agent_node.agent.Agent. An unusable output is published anyway (parse_ok false, with
the reason) so the driver answers with feedback and the reward node penalises it; the node keeps going.
Without `policy.model` it uses the embedded default (agent_node.default_model). `era-agent-node`
(agent_node.node) runs it.
"""
from __future__ import annotations

import collections
from dataclasses import dataclass, field, replace

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from era_msgs.msg import AgentAction as AgentActionMsg
from era_msgs.msg import Observation as ObservationMsg
from era_msgs.msg import TaskInfo as TaskInfoMsg
from rclpy.node import Node
from std_msgs.msg import Header

from agent_node.agent import Agent
from agent_node.default_model import default_model_dir
from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import SamplingOptions
from era_ros.agent_framework.context import ContextConfig
from era_ros.contract import convert, topics
from era_ros.contract.messages import KIND_NONE
from era_ros.graph.action_resend import RESEND_S, ActionResender
from era_ros.graph.node_runtime import declare_config


KEEP_TASKS = 16


@dataclass
class AgentNodeConfig:
    """The node's parameters nest the cores' own configs: ``-p policy.model:=DIR``,
    ``-p sampling.temperature:=0.7``, ``-p context.history_steps:=none`` (the full history)."""

    policy: HFPolicyConfig = field(default_factory=HFPolicyConfig, metadata={
        "help": "the VLM backend; an empty policy.model means the embedded tiny default"})
    tiny_size: str = field(default="s", metadata={"help": "size preset of the embedded default (xs, s, m)"})
    sampling: SamplingOptions = field(default_factory=SamplingOptions, metadata={
        "help": "decoding of each turn's response; greedy by default"})
    context: ContextConfig = field(default_factory=ContextConfig, metadata={
        "help": "what of the past enters interaction_history; ERA's self-summarization by default"})
    action_resend_s: float = field(default=RESEND_S, metadata={
        "help": "send a turn's action again after this many seconds without the next observation (a lost "
                "message must not stall the episode); 0: never"})


class AgentNode(Node):
    def __init__(self):
        super().__init__("agent_node")
        cfg = declare_config(self, AgentNodeConfig)
        model = cfg.policy.model or str(default_model_dir(cfg.tiny_size))
        self.policy = HFPolicy(replace(cfg.policy, model=model))
        self.agent = Agent(self.policy, cfg.context, cfg.sampling)
        self.tasks: dict[str, object] = {}
        self.waiting: dict[str, list[ObservationMsg]] = {}
        self.answered: collections.deque = collections.deque(maxlen=64)
        self.create_subscription(TaskInfoMsg, topics.TASK_INFO, self.on_task, topics.READER_QOS[topics.TASK_INFO])
        self.create_subscription(ObservationMsg, topics.OBSERVATION, self.on_observation,
                                 topics.READER_QOS[topics.OBSERVATION])
        self.diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, topics.QOS[topics.DIAGNOSTICS])
        # Last: clients take a publisher on `action` to mean the actor is ready to be sent observations.
        self.pub = ActionResender(self, self.create_publisher(topics.message_types()[topics.ACTION], topics.ACTION,
                                                             topics.QOS[topics.ACTION]), cfg.action_resend_s)
        self.get_logger().info(f"policy loaded from {model}")

    def on_task(self, msg: TaskInfoMsg) -> None:
        self.tasks[msg.episode_id] = convert.msg_to_task_info(msg)
        while len(self.tasks) > KEEP_TASKS:  # a replay can queue observations of earlier episodes
            self.tasks.pop(next(iter(self.tasks)))
        for obs in self.waiting.pop(msg.episode_id, []):
            self.on_observation(obs)

    def on_observation(self, msg: ObservationMsg) -> None:
        self.pub.observed(msg.episode_id, msg.step)
        if msg.done or (msg.episode_id, msg.step) in self.answered:
            return
        task = self.tasks.get(msg.episode_id)
        if task is None:  # the latched task info can arrive after the first observation
            self.waiting.setdefault(msg.episode_id, []).append(msg)
            return
        try:
            obs = convert.msg_to_observation(msg)
        except convert.ConversionError as exc:   # a driver's bug: say so, answer, stay up for the next turn
            self.get_logger().error(f"{msg.episode_id}/{msg.step}: unusable observation: {exc}")
            self.answered.append((msg.episode_id, msg.step))
            self.pub.publish(AgentActionMsg(episode_id=msg.episode_id, step=msg.step, kind=KIND_NONE, skill_id=-1,
                                            parse_ok=False, parse_error=f"unusable observation: {exc}"))
            self.publish_diagnostics(msg, DiagnosticStatus.ERROR, f"unusable observation: {exc}")
            return
        if self.agent.task is not task:
            self.agent.start(task)
        turn = self.agent.act(obs)
        self.answered.append((msg.episode_id, msg.step))
        self.pub.publish(convert.action_to_msg(turn.action, self.get_clock().now().to_msg()))
        g = turn.generation
        status = "ok" if turn.action.parse_ok else f"unusable ({turn.action.parse_error})"
        self.get_logger().info(f"{msg.episode_id}/{msg.step}: {len(g.token_ids)} tokens in {g.seconds:.2f} s, "
                               f"prompt {g.prompt_tokens} tokens, action {status}")
        self.publish_diagnostics(msg, DiagnosticStatus.OK if turn.action.parse_ok else DiagnosticStatus.WARN,
                                 f"action {status}", prompt_tokens=g.prompt_tokens,
                                 response_tokens=len(g.token_ids), generate_s=f"{g.seconds:.4f}")

    def publish_diagnostics(self, msg: ObservationMsg, level: bytes, message: str, **figures) -> None:
        """One status per turn, keyed by episode and step, so a harness can count each turn's input tokens
        and any ROS diagnostics viewer shows the agent's health."""
        values = {"episode_id": msg.episode_id, "step": msg.step, "prompt_tokens": 0, **figures}
        status = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(), message=message,
                                  values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        self.diagnostics.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[status]))
