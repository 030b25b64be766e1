"""The ERA agent of one environment, free of ROS: prompt -> VLM -> parsed action.

Per turn it takes the prompts from era_ros.agent_framework.turn_prompt (the builder the datasets and PPO
use too, so a deployed agent sees exactly the prompts it was trained on), asks the policy for a response
with the current image, parses it, and hands the parse back to the builder for the next turn's history.
"""
from __future__ import annotations

from dataclasses import dataclass

from agent_node.policy import Generation, Policy, Prompt, SamplingOptions
from era_ros.agent_framework.context import ContextConfig
from era_ros.agent_framework.response import ParsedResponse, parse_response, to_agent_action
from era_ros.agent_framework.turn_prompt import TurnPrompts
from era_ros.contract.messages import AgentAction, Observation, TaskInfo


@dataclass
class AgentTurn:
    """Everything one turn produced, for the trainer (prompt and tokens) and for logs."""

    prompt: Prompt
    generation: Generation
    parsed: ParsedResponse
    action: AgentAction


class Agent:
    def __init__(self, policy: Policy, context: ContextConfig | None = None,
                 sampling: SamplingOptions | None = None, count_tokens=None):
        self.policy = policy
        self.sampling = sampling or SamplingOptions()
        self.prompts = TurnPrompts(context, count_tokens)

    @property
    def task(self) -> TaskInfo | None:
        return self.prompts.task

    def start(self, task: TaskInfo) -> None:
        self.prompts.start(task)

    def act(self, obs: Observation) -> AgentTurn:
        prompt = Prompt(system=self.prompts.system, user=self.prompts.user_prompt(obs), image=obs.image)
        generation = self.policy.generate(prompt, self.sampling)
        parsed = parse_response(generation.text, obs.level, self.task.skills)
        self.prompts.record(obs.step, parsed)
        return AgentTurn(prompt, generation, parsed, to_agent_action(parsed, obs.episode_id, obs.step, generation.text))
