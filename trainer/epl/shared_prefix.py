"""Shared-prefix forward: the system prompt of a batch is run once, not once per sample.

Every EPL sample of a level begins with the same tokens: the chat template's system turn (the appendix
prompt) and the opening of the user turn, up to the image: a large share of a low-level sample and of
the compute of a CPU step (docs/results.md, "Shared-prefix EPL forward"). This module runs those common
tokens for one row, repeats their keys and values over the batch, and runs only the rest of each sample on top. The
result is the same function of the weights as the plain forward (same logits and, through the repeat,
the same gradients, up to float rounding; tests/trainer/epl/test_shared_prefix.py checks both): the prefix
simply is not recomputed.

The prefix stops before the first image placeholder, because image embeddings differ per sample, and
before the first column where the rows differ. Rotary positions are the model's own: Qwen2.5-VL's 3-D ones
computed for the full sequences and split at the same column; the other families number the tokens, and a
forward over the cache continues the numbering by itself (agent_node.families).
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn
from transformers import DynamicCache

from agent_node.families import Family

TEXT_KEYS = ("mm_token_type_ids", "token_type_ids")   # per-token inputs besides the ids and the mask


def common_prefix_length(input_ids: torch.Tensor, attention_mask: torch.Tensor, vision: torch.Tensor) -> int:
    """Columns, from the left, in which every row holds the same attended text token (``vision`` marks the
    image placeholders)."""
    same = (input_ids == input_ids[:1]).all(0) & attention_mask.bool().all(0) & ~vision.any(0)
    differs = (~same).nonzero()
    return int(differs[0, 0]) if len(differs) else input_ids.shape[1]


class SharedPrefixLM(nn.Module):
    """Wraps a VLM so that ``forward(**batch)`` returns ``(logits, offset)``: logits of the positions from
    ``offset`` on (the ones before are prompt tokens, which carry no loss). Being one module, it can be
    wrapped in DistributedDataParallel as the model itself would be. ``enabled=False`` is the plain forward
    (offset 0), for comparison and for gradient checkpointing, whose checkpointed layers do not keep a
    cache. ``vision_ids`` are the family's image placeholder token ids."""

    def __init__(self, model: nn.Module, family: Family, vision_ids: Sequence[int], enabled: bool = True,
                 min_prefix: int = 16):
        super().__init__()
        self.model = model
        self.family = family
        self.register_buffer("vision_ids", torch.as_tensor(list(vision_ids), dtype=torch.long), persistent=False)
        self.enabled = enabled
        self.min_prefix = min_prefix

    def forward(self, input_ids, attention_mask, logits_to_keep: int = 0, **rest) -> tuple[torch.Tensor, int]:
        """``logits_to_keep`` (0: all) asks for the logits of the last positions only; the offset returned
        is then that of the first position kept."""
        batch, length = input_ids.shape
        text = {k: rest.pop(k) for k in TEXT_KEYS if k in rest}   # what is left are the image inputs
        vision = torch.isin(input_ids, self.vision_ids.to(input_ids.device))
        if "mm_token_type_ids" in text:
            vision |= text["mm_token_type_ids"] != 0
        # The last token is kept out of the prefix so the suffix is never empty.
        n = min(common_prefix_length(input_ids, attention_mask, vision), input_ids.shape[1] - 1) \
            if self.enabled and batch > 1 else 0
        keep = min(logits_to_keep or length, length - n)
        if n < self.min_prefix:
            keep = min(logits_to_keep or length, length)
            return self.model(input_ids=input_ids, attention_mask=attention_mask, use_cache=False, logits_to_keep=keep,
                              **text, **rest).logits, length - keep
        positions = self.family.rope_positions(self.model, {"input_ids": input_ids, "attention_mask": attention_mask,
                                                            **text, **rest})
        cache = DynamicCache(config=self.model.config)
        self.model(input_ids=input_ids[:1, :n], attention_mask=attention_mask[:1, :n],
                   position_ids=None if positions is None else positions[:, :1, :n], cache=cache,
                   use_cache=True, logits_to_keep=1)
        cache.batch_repeat_interleave(batch)
        logits = self.model(input_ids=input_ids[:, n:], attention_mask=attention_mask,
                            position_ids=None if positions is None else positions[:, :, n:], cache=cache,
                            use_cache=True, logits_to_keep=keep, **{k: v[:, n:] for k, v in text.items()}, **rest).logits
        return logits, length - keep
