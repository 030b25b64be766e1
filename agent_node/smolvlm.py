"""SmolVLM's folder layout, as this project writes it: an Idefics3 model (a SigLIP-style vision encoder, a
pixel-shuffle connector, a Llama text model) with one tile per camera image, and SmolLM2's ChatML
conversation with an image slot. The pretrained default (agent_node.pretrained_model) and the tiny random
Idefics3 folder of the family tests (agent_node.tiny_model) are both laid out by it, so they open alike with
`AutoModelForImageTextToText` + `AutoProcessor`.

One tile (no image splitting) at scale factor 2 costs (side / patch)^2 / 4 image tokens: 49 at 224 px with
16 px patches, plus the three tags around them, where SmolVLM's default splitting would cost hundreds.
"""
from __future__ import annotations

from transformers import Idefics3Processor, PreTrainedTokenizerBase
from transformers.models.idefics3.image_processing_pil_idefics3 import Idefics3ImageProcessorPil

# The tokens Idefics3's processor writes around and for an image, and SmolVLM's end of a turn.
IMAGE_TOKENS = ("<fake_token_around_image>", "<image>", "<global-img>", "<end_of_utterance>")
SCALE_FACTOR = 2

# SmolLM2-Instruct's ChatML conversation, string or multimodal content, an image part written as the one
# `<image>` the processor expands. No newline may follow a block tag (transformers renders with trim_blocks).
CHAT_TEMPLATE = (
    "{% for message in messages %}"
    "{{ '<|im_start|>' + message['role'] + '\n' }}"
    "{% if message['content'] is string %}{{ message['content'] }}"
    "{% else %}{% for part in message['content'] %}"
    "{% if part['type'] == 'image' %}{{ '<image>' }}"
    "{% elif part['type'] == 'text' %}{{ part['text'] }}"
    "{% endif %}{% endfor %}{% endif %}"
    "{{ '<|im_end|>\n' }}"
    "{% endfor %}"
    "{% if add_generation_prompt %}{{ '<|im_start|>assistant\n' }}{% endif %}"
)


def image_tokens(image_size: int, patch_size: int) -> int:
    """Image placeholders a one-tile image costs after the connector's pixel shuffle."""
    side = image_size // patch_size
    if side % SCALE_FACTOR:
        raise ValueError(f"image_size {image_size} / patch {patch_size} = {side} patches a side, not a multiple "
                         f"of the scale factor {SCALE_FACTOR}")
    return (side // SCALE_FACTOR) ** 2


def build_processor(tokenizer: PreTrainedTokenizerBase, image_size: int, patch_size: int) -> Idefics3Processor:
    """The processor of a one-tile folder (PIL image processing: torchvision cannot load here)."""
    image_processor = Idefics3ImageProcessorPil(do_image_splitting=False, size={"longest_edge": image_size},
                                                max_image_size={"longest_edge": image_size})
    return Idefics3Processor(image_processor=image_processor, tokenizer=tokenizer,
                             image_seq_len=image_tokens(image_size, patch_size), chat_template=CHAT_TEMPLATE)
