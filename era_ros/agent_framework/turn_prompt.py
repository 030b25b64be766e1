"""The prompts of one episode, turn by turn: the one place the agent's input is assembled.

The deployed agent, the PPO rollouts and the datasets rebuilt from bags all go through this class, so a
model is trained on exactly the input layout it meets at deployment: the level's system prompt with the
episode's skill set, then per turn the user prompt whose interaction_history the context manager keeps
(self-summarization by default). A turn's thought and action enter the history only with the
environment's feedback on them, which arrives with the next observation.
"""
from __future__ import annotations

from collections.abc import Callable

from era_ros.agent_framework.context import ContextConfig, ContextManager
from era_ros.agent_framework.prompts import additional_info, system_prompt
from era_ros.agent_framework.response import ParsedResponse
from era_ros.contract.messages import LOW, Observation, TaskInfo


class TurnPrompts:
    """Call ``start`` at every episode, then per turn ``user_prompt`` and ``record`` (the parsed response)."""

    def __init__(self, context: ContextConfig | None = None, count_tokens: Callable[[str], int] | None = None):
        self.context = ContextManager(context, count_tokens) if count_tokens else ContextManager(context)
        self.task: TaskInfo | None = None
        self.system = ""
        self.pending: tuple[int, str, str] | None = None  # (step, thought, action text) awaiting feedback

    def start(self, task: TaskInfo) -> None:
        self.task = task
        self.system = system_prompt(task.level, task.skills, self.context.config.skill_list)
        self.context.reset(task.instruction)
        self.pending = None

    def user_prompt(self, obs: Observation) -> str:
        """This turn's user prompt; ``obs.feedback`` answers the previous turn and completes its entry."""
        if self.task is None or obs.episode_id != self.task.episode_id:
            raise ValueError(f"observation of episode {obs.episode_id!r} before its task info (call start)")
        if self.pending is not None:
            step, thought, action_text = self.pending
            self.context.record(step, thought, action_text, obs.feedback)
            self.pending = None
        return self.context.prompt(additional_info(obs.objects) if obs.level == LOW else None)

    def record(self, step: int, parsed: ParsedResponse) -> None:
        """The response of turn ``step``, as parsed: an unusable one enters the history as what was read."""
        self.pending = (step, parsed.thought, parsed.action_text)
