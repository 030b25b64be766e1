"""The context manager: what of the past goes into interaction_history ("Self-Summarization", paper).

ERA trains the model to fold the whole past into its latest reflection, so one previous turn (thought,
action, feedback) is enough and the input stays O(1) in the turn number. The paper's Table "history
length" also keeps 0, 3 or 5 turns, with or without the reflection; these are the same manager with a
different config, so the ablation runs through the identical prompt code.
"""
from __future__ import annotations

import re
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from era_ros.agent_framework.prompts import history_entry, user_prompt
from era_ros.agent_framework.response import format_thought, split_thought

_WORD_OR_MARK = re.compile(r"\w+|[^\w\s]")


def approximate_token_count(text: str) -> int:
    """Words plus punctuation marks. Only an approximation of a BPE tokenizer (which splits rare words
    and numbers further); it keeps benches and tests free of model files. Plug in the real one for figures
    comparable to the paper."""
    return len(_WORD_OR_MARK.findall(text))


@dataclass
class ContextConfig:
    history_steps: int | None = field(default=1, metadata={
        "help": "previous turns kept in interaction_history: 1 is ERA's self-summarization, 0/3/5 the paper's "
                "history-length ablation, None the full history (grows linearly)"})
    keep_reflection: bool = field(default=True, metadata={
        "help": "keep the model's reasoning_and_reflection in each history entry's thinking; False is the "
                "ablation 'w/o self-summarization' (the rest of the thought, action and feedback stay)"})
    skill_list: str = field(default="paper", metadata={
        "help": "how the high-level system prompt writes each skill: paper ([id, 'name']) or named (the id again "
                "after the name; era_ros.agent_framework.prompts.SKILL_LISTS); a model is trained with one"})


# ContextConfig is the agent's context as a whole: what of the past enters interaction_history, and how the
# system prompt writes the skill set; the deployed agent, PPO and the datasets all take it from here.


class ContextManager:
    """One episode's history. Call ``prompt`` before generating and ``record`` once the env answered."""

    def __init__(self, config: ContextConfig | None = None,
                 count_tokens: Callable[[str], int] = approximate_token_count):
        self.config = config or ContextConfig()
        if self.config.history_steps is not None and self.config.history_steps < 0:
            raise ValueError(f"history_steps must be >= 0 or None, got {self.config.history_steps}")
        self.count_tokens = count_tokens
        self.reset("")

    def reset(self, instruction: str) -> None:
        self.instruction = instruction
        self.entries: deque[dict] = deque(maxlen=self.config.history_steps)
        self.input_tokens: list[int] = []

    def record(self, step_id: int, thought: str, action_text: str, env_feedback: str) -> None:
        if not self.config.keep_reflection:
            thought = format_thought(replace(split_thought(thought), reasoning_and_reflection=""))
        self.entries.append(history_entry(step_id, thought, action_text, env_feedback))

    def interaction_history(self) -> list[dict]:
        return list(self.entries)

    def prompt(self, additional_info: str | None = None) -> str:
        """This turn's user prompt; its token count is appended to ``input_tokens``."""
        text = user_prompt(self.instruction, self.interaction_history(), additional_info)
        self.input_tokens.append(self.count_tokens(text))
        return text
