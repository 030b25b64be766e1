"""Shared-prefix forward: the system prompt of a batch is run once, not once per sample.

Every EPL sample of a level begins with the same tokens: the chat template's system turn (the appendix
prompt) and the opening of the user turn, up to the image: a large share of a low-level sample and of
the compute of a CPU step (docs/results.md has the measured speed-up). This module runs those common tokens for one
row, repeats their keys and values over the batch, and runs only the rest of each sample on top. The
result is the same function of the weights as the plain forward (same logits and, through the repeat,
the same gradients, up to float rounding; tests/trainer/test_shared_prefix.py checks both): the prefix
simply is not recomputed.

The prefix stops before the first image token, because image embeddings differ per sample, and before
the first column where the rows differ. Rotary positions are the model's own 3-D ones, computed for the
full sequences and split at the same column.
"""
from __future__ import annotations

import torch
from torch import nn
from transformers import DynamicCache


def common_prefix_length(input_ids: torch.Tensor, attention_mask: torch.Tensor,
                         mm_token_type_ids: torch.Tensor | None) -> int:
    """Columns, from the left, in which every row holds the same attended text token."""
    same = (input_ids == input_ids[:1]).all(0) & attention_mask.bool().all(0)
    if mm_token_type_ids is not None:
        same &= (mm_token_type_ids == 0).all(0)
    differs = (~same).nonzero()
    return int(differs[0, 0]) if len(differs) else input_ids.shape[1]


class SharedPrefixLM(nn.Module):
    """Wraps a Qwen2.5-VL model so that ``forward(**batch)`` returns ``(logits, offset)``: logits of the
    positions from ``offset`` on (the ones before are prompt tokens, which carry no loss). Being one
    module, it can be wrapped in DistributedDataParallel as the model itself would be. ``enabled=False``
    is the plain forward (offset 0), for comparison and for gradient checkpointing, whose checkpointed
    layers do not keep a cache."""

    def __init__(self, model: nn.Module, enabled: bool = True, min_prefix: int = 16):
        super().__init__()
        self.model = model
        self.enabled = enabled
        self.min_prefix = min_prefix

    def forward(self, input_ids, attention_mask, mm_token_type_ids=None, pixel_values=None,
                image_grid_thw=None) -> tuple[torch.Tensor, int]:
        batch = input_ids.shape[0]
        # The last token is kept out of the prefix so the suffix is never empty.
        n = min(common_prefix_length(input_ids, attention_mask, mm_token_type_ids), input_ids.shape[1] - 1) \
            if self.enabled and batch > 1 else 0
        images = {"pixel_values": pixel_values, "image_grid_thw": image_grid_thw} if pixel_values is not None else {}
        if n < self.min_prefix:
            return self.model(input_ids=input_ids, attention_mask=attention_mask, mm_token_type_ids=mm_token_type_ids,
                              use_cache=False, **images).logits, 0
        positions = None
        if image_grid_thw is not None:
            positions, _ = self.model.model.get_rope_index(input_ids, mm_token_type_ids=mm_token_type_ids,
                                                           image_grid_thw=image_grid_thw,
                                                           attention_mask=attention_mask)
        cache = DynamicCache(config=self.model.config)
        self.model(input_ids=input_ids[:1, :n], attention_mask=attention_mask[:1, :n],
                   position_ids=None if positions is None else positions[:, :1, :n], cache=cache,
                   use_cache=True, logits_to_keep=1)
        cache.batch_repeat_interleave(batch)
        rest = {"mm_token_type_ids": mm_token_type_ids[:, n:]} if mm_token_type_ids is not None else {}
        logits = self.model(input_ids=input_ids[:, n:], attention_mask=attention_mask,
                            position_ids=None if positions is None else positions[:, :, n:], cache=cache,
                            use_cache=True, **rest, **images).logits
        return logits, n
