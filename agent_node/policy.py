"""The one interface every VLM policy backend implements, and the sampling distribution it reports.

The agent node only needs text; PPO also needs to know exactly which tokens were sampled and with what
probability, and to score the same tokens again later with gradients. So a backend returns the token ids
and their log-probs with the text, and exposes the model inputs of a prompt (`build_inputs`) for
re-scoring instead of making the trainer rebuild the chat layout itself.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch


@dataclass
class Prompt:
    """One turn of the agent: the level's system prompt, the user prompt and the current camera image."""

    system: str
    user: str
    image: np.ndarray | None  # H x W x 3 uint8, rgb; None for text-only prompts


@dataclass
class SamplingOptions:
    max_new_tokens: int = field(default=512, metadata={"help": "stop after this many response tokens"})
    temperature: float = field(default=0.0, metadata={
        "help": "softmax temperature; 0 = greedy decoding (log-probs are then the model's own, T = 1)"})
    top_p: float = field(default=1.0, metadata={"help": "nucleus sampling mass (1 = off); ignored when greedy"})
    seed: int | None = field(default=None, metadata={
        "help": "seed torch's RNG before sampling, for reproducible rollouts (None: leave the RNG alone)"})

    @property
    def greedy(self) -> bool:
        return self.temperature <= 0


@dataclass
class Generation:
    text: str                # decoded response; ERA special tokens kept, the final end-of-turn token dropped
    token_ids: list[int]     # every sampled token, the end-of-turn token included when generation stopped on it
    logprobs: list[float]    # log-prob of each token under the distribution it was sampled from
    prompt_tokens: int       # length of the model input, image tokens included
    seconds: float = 0.0     # wall time of the generate call alone (no preprocessing); a batch's for batched rows

    @property
    def tokens_per_second(self) -> float:
        return len(self.token_ids) / self.seconds if self.seconds > 0 else 0.0


class Policy(ABC):
    @abstractmethod
    def generate(self, prompt: Prompt, options: SamplingOptions | None = None) -> Generation:
        """Sample one response to `prompt`."""

    @abstractmethod
    def build_inputs(self, prompt: Prompt, response_ids: Sequence[int] = ()) -> Mapping[str, torch.Tensor]:
        """Model inputs (batch of one) for `prompt` followed by `response_ids`, on the model's device.

        The response occupies the last len(response_ids) positions of input_ids, so the logits that
        predict it are ``logits[:, -len(response_ids) - 1:-1]``.
        """


def sampling_logprobs(logits: torch.Tensor, token_ids: torch.Tensor, temperature: float = 1.0,
                      top_p: float = 1.0, suppressed: Sequence[int] = ()) -> torch.Tensor:
    """Log-probs of `token_ids` under the distribution `generate` samples from with these options.

    Mirrors transformers' processors (the `suppressed` tokens removed, then temperature, then nucleus
    with the most likely token always kept), so a re-scoring pass reproduces the log-probs recorded at
    rollout time. Greedy options (temperature 0) score under the model's own distribution, less the
    suppressed tokens. logits: (..., T, V); token_ids: (..., T).
    """
    logits = logits.float()
    if suppressed:
        logits = logits.index_fill(-1, torch.as_tensor(list(suppressed), device=logits.device), float("-inf"))
    if temperature > 0:
        logits = logits / temperature
        if top_p < 1.0:
            sorted_logits, order = torch.sort(logits, dim=-1)
            drop = sorted_logits.softmax(-1).cumsum(-1) <= 1 - top_p
            drop[..., -1] = False
            logits = logits.masked_fill(drop.scatter(-1, order, drop), float("-inf"))
    return logits.log_softmax(-1).gather(-1, token_ids.unsqueeze(-1)).squeeze(-1)
