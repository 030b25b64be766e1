"""A random model in the shape of a real checkpoint: the widths, heads, vocabulary and vision tower of
Qwen2.5-VL-3B-Instruct (the paper's model) with only a few layers, in bf16.

No 3B checkpoint can be had here, yet the path a user with one takes (bf16 weights, a 151,936-row
embedding, 2 KV heads, a 1,280-wide ViT, sharded training) must run before it meets a GPU. Each layer
kept has exactly the real one's tensors, so per-layer memory and compute are the 3B's; `era plan` scales
to the full depth. The tokenizer is the tiny model's (a few thousand tokens): the rows past it are never
fed in, and the backend never samples them.
"""
from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from transformers import GenerationConfig, Qwen2_5_VLConfig, Qwen2_5_VLForConditionalGeneration

from agent_node import tiny_model
from era_ros.errors import InputError


@dataclass(frozen=True)
class Shape:
    """A published checkpoint's config.json: its sizes at full depth, vocabulary and rotary base."""

    size: tiny_model.TinySize = field(metadata={"help": "widths, heads and full depths of text model and ViT"})
    vocab_size: int = field(metadata={"help": "embedding rows (above the tokenizer's length, as Qwen's)"})
    rope_theta: float = field(metadata={"help": "rotary base"})


# Qwen/Qwen2.5-VL-3B-Instruct's config.json (its fullatt blocks are every 8th: 7, 15, 23, 31).
SHAPES = {"qwen2.5-vl-3b": Shape(tiny_model.TinySize(2048, 36, 16, 2, 11008, 1280, 32, 16, 3420), 151936, 1_000_000.0)}


@dataclass
class ShapedModelConfig:
    """What `era model init --shape` builds; written to era_shaped_model.json beside the weights."""

    shape: str = field(default="qwen2.5-vl-3b", metadata={"help": f"checkpoint shape, one of {sorted(SHAPES)}"})
    layers: int = field(default=2, metadata={"help": "text decoder layers kept (the ViT keeps as many)"})
    image_size: int = field(default=112, metadata={"help": "camera image side the processor resizes to"})
    seed: int = field(default=0, metadata={"help": "seed of the weight initialisation"})


def shaped_config(cfg: ShapedModelConfig, tokenizer) -> Qwen2_5_VLConfig:
    """The checkpoint's config with ``cfg.layers`` text and vision layers."""
    s = SHAPES[cfg.shape]
    size = dataclasses.replace(s.size, num_layers=cfg.layers, vision_depth=cfg.layers)
    return tiny_model.qwen_config(size, tokenizer, s.vocab_size, 128_000, s.rope_theta, dtype="bfloat16")


def init_shaped_model(out_dir: str | os.PathLike, shape: str = "qwen2.5-vl-3b", layers: int = 2,
                      image_size: int = 112, seed: int = 0) -> Path:
    """Write the shaped model into out_dir in bf16 (weights, the tiny tokenizer, processor, generation config)."""
    cfg = ShapedModelConfig(shape=shape, layers=layers, image_size=image_size, seed=seed)
    if cfg.shape not in SHAPES:
        raise InputError(f"unknown shape {cfg.shape!r}; choose one of {', '.join(sorted(SHAPES))}")
    if not 1 <= cfg.layers <= SHAPES[cfg.shape].size.num_layers:
        raise InputError(f"layers must be 1..{SHAPES[cfg.shape].size.num_layers}, not {cfg.layers}")
    tokenizer = tiny_model.build_tokenizer(tiny_model.TinyModelConfig())
    torch.manual_seed(cfg.seed)
    model = Qwen2_5_VLForConditionalGeneration(shaped_config(cfg, tokenizer)).to(torch.bfloat16).eval()
    model.generation_config = GenerationConfig(bos_token_id=None, eos_token_id=tokenizer.eos_token_id,
                                               pad_token_id=tokenizer.pad_token_id)
    out = Path(out_dir)
    model.save_pretrained(out)
    tiny_model.build_processor(tokenizer, cfg.image_size).save_pretrained(out)
    (out / "era_shaped_model.json").write_text(json.dumps(asdict(cfg), indent=2) + "\n")
    return out
