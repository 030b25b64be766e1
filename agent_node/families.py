"""What differs between VLM families, in one small seam, so that the policy backend, the critic, EPL and PPO
run one code path for every folder `AutoModelForImageTextToText` + `AutoProcessor` open.

Three families are known: Qwen2.5-VL (the paper's), Idefics3 (SmolVLM's class, the pretrained embedded
default) and LLaVA. They differ in:
- the image placeholders their chat text holds (a response must never hold one: the processor would look
  for an image for it);
- how the processor takes the images of a batch (Qwen2.5-VL and LLaVA: one flat list; Idefics3: a list per
  prompt);
- which modules are the vision encoder and which the projector into the text model (frozen with the
  encoder, or trained with the text model, as ERA does);
- rotary positions: Qwen2.5-VL's are 3-D and computed from the image grid; the others number the tokens
  1-D, so a continuation over a cache needs none passed;
- the processor of a Qwen2.5-VL folder, which is loaded without its video processor (load_processor).
Everything else (the chat template, the tokenizer, the image processing, the forward) is the folder's own.
"""
from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn

from era_ros.errors import InputError


@dataclass(frozen=True)
class Family:
    name: str
    vision_tokens: tuple[str, ...]                  # placeholders of the chat text, never in a response
    nested_images: bool                             # the processor takes one list of images per prompt
    encoder: Callable[[nn.Module], nn.Module]       # the vision encoder of a loaded model
    projector: Callable[[nn.Module], nn.Module]     # the vision-to-text projector ("merger")
    rope_3d: bool = False                           # Qwen2.5-VL's multimodal rotary positions

    def batch_images(self, images: Sequence) -> list:
        return [[image] for image in images] if self.nested_images else list(images)

    def rope_positions(self, model: nn.Module, inputs: dict) -> torch.Tensor | None:
        """The model's own positions of ``inputs`` (3-D for Qwen2.5-VL); None where they are the token
        index, which a forward over a cache continues by itself."""
        if not self.rope_3d or inputs.get("image_grid_thw") is None:
            return None
        positions, _ = model.model.get_rope_index(inputs["input_ids"], mm_token_type_ids=inputs["mm_token_type_ids"],
                                                  image_grid_thw=inputs["image_grid_thw"],
                                                  attention_mask=inputs["attention_mask"])
        return positions


QWEN = Family("qwen2_5_vl", ("<|image_pad|>", "<|video_pad|>", "<|vision_start|>", "<|vision_end|>"),
              nested_images=False, encoder=lambda m: m.model.visual, projector=lambda m: m.model.visual.merger,
              rope_3d=True)
IDEFICS3 = Family("idefics3", ("<image>", "<fake_token_around_image>", "<global-img>"), nested_images=True,
                  encoder=lambda m: m.model.vision_model, projector=lambda m: m.model.connector)
LLAVA = Family("llava", ("<image>",), nested_images=False, encoder=lambda m: m.model.vision_tower,
               projector=lambda m: m.model.multi_modal_projector)
FAMILIES = {f.name: f for f in (QWEN, IDEFICS3, LLAVA)}


def family_of(folder: str | Path) -> Family:
    """The family of a model folder, from its config.json's model_type."""
    model_type = json.loads((Path(folder) / "config.json").read_text()).get("model_type", "")
    if model_type not in FAMILIES:
        raise InputError(f"{folder}: model_type {model_type!r} is not a VLM family this backend knows "
                         f"({', '.join(FAMILIES)})")
    return FAMILIES[model_type]
