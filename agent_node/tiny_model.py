"""The embedded default policy: a small, randomly initialised model with the real Qwen2.5-VL architecture.

Nothing is downloaded. `init_tiny_model` trains a byte-level BPE tokenizer on text this module generates
(the paper's prompt and response formats, object names, colours, shapes, numbers), builds a
`Qwen2_5_VLConfig` sized for a 2-core CPU, initialises the weights from a seed, and writes a folder that
`HFPolicy` loads exactly like a real Qwen2.5-VL checkpoint. Everything the ERA pipeline does to the 3B
model (EPL fine-tuning, PPO) can therefore run end to end on a laptop, just with a weaker model.

The tokenizer differs from Qwen's on purpose: digits are grouped up to three at a time, so every integer
an action can contain (0..120) is a single token and an action vector costs one token per number.

The folder holds only stock transformers classes (`PaddleOCRVLProcessor`, see `hf_backend.load_processor`),
so a user's own script opens it with `AutoProcessor` and `AutoModelForImageTextToText`.

`family` builds the same tiny sizes as the other VLM families the backend knows (agent_node.families): an
Idefics3 (SmolVLM) folder and a LLaVA one, a Llama text model with a small vision encoder each, on the same
tokenizer. They exist for the tests that every family loads, generates, re-scores, and trains under EPL and
PPO; the embedded default stays Qwen2.5-VL-shaped.
"""
from __future__ import annotations

import json
import os
import random
from dataclasses import asdict, dataclass, field
from pathlib import Path

import PIL.Image  # noqa: F401  (Pillow: the only image backend without torchvision; fail here, clearly)
import torch
from tokenizers import Regex, Tokenizer, decoders, normalizers, pre_tokenizers, trainers
from tokenizers.models import BPE
from transformers import (CLIPVisionConfig, GenerationConfig, Idefics3Config, Idefics3ForConditionalGeneration,
                          LlavaConfig, LlavaForConditionalGeneration, LlavaProcessor, PaddleOCRVLProcessor,
                          PreTrainedTokenizerFast, Qwen2_5_VLConfig, Qwen2_5_VLForConditionalGeneration)
from transformers.models.llava.image_processing_pil_llava import LlavaImageProcessorPil
from transformers.models.qwen2_vl.image_processing_pil_qwen2_vl import Qwen2VLImageProcessorPil
from transformers.utils.chat_template_utils import render_jinja_template

from agent_node import smolvlm
from agent_node.families import FAMILIES, IDEFICS3, LLAVA, QWEN
from agent_node.hf_backend import IMAGE_TOKEN
from era_ros.agent_framework import prompts
from era_ros.contract.action_space import ALFRED_OBJECTS, ANGLE_RANGE, COLORS, POSITION_RANGE, SKILL_NAMES, Skill
from era_ros.contract.action_space import skill_name, skill_takes_object
from era_ros.contract.messages import HIGH, LOW, ObjectState
from era_ros.agent_framework.response import SPECIAL_TOKENS as ERA_TOKENS
from era_ros.agent_framework.response import ThoughtFields, format_response, format_skill_action, format_thought, format_vector_action


# Qwen2.5-VL's own special tokens, so the tiny folder is laid out like a real checkpoint.
QWEN_TOKENS = ("<|endoftext|>", "<|im_start|>", "<|im_end|>", "<|object_ref_start|>", "<|object_ref_end|>",
               "<|box_start|>", "<|box_end|>", "<|quad_start|>", "<|quad_end|>", "<|vision_start|>",
               "<|vision_end|>", "<|vision_pad|>", "<|image_pad|>", "<|video_pad|>")
SPECIAL_TOKENS = QWEN_TOKENS + ERA_TOKENS
EOS, PAD = "<|im_end|>", "<|endoftext|>"
MAX_INTEGER_TOKEN = max(POSITION_RANGE[1], ANGLE_RANGE[1])

# Qwen2's split rule with one change: \p{N}{1,3} instead of \p{N}.
PRETOKENIZE_REGEX = (r"""(?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}{1,3}"""
                     r"""| ?[^\s\p{L}\p{N}]+[\r\n]*|\s*[\r\n]+|\s+(?!\S)|\s+""")

# The Qwen2-VL conversation layout, the only definition of it here (the tokenizer corpus is rendered from it):
# string or multimodal content, one vision block per image. No newline may follow a block tag (transformers
# renders with trim_blocks).
CHAT_TEMPLATE = (
    "{% for message in messages %}"
    "{% if loop.first and message['role'] != 'system' %}"
    "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n"
    "{% endif %}"
    "<|im_start|>{{ message['role'] }}\n"
    "{% if message['content'] is string %}{{ message['content'] }}"
    "{% else %}{% for part in message['content'] %}"
    "{% if part['type'] == 'image' %}<|vision_start|><|image_pad|><|vision_end|>"
    "{% elif part['type'] == 'video' %}<|vision_start|><|video_pad|><|vision_end|>"
    "{% elif part['type'] == 'text' %}{{ part['text'] }}"
    "{% endif %}{% endfor %}{% endif %}"
    "<|im_end|>\n"
    "{% endfor %}"
    "{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}"
)

SHAPES = ("cube", "star", "cylinder", "triangular prism", "moon", "container", "shape sorter", "sponge",
          "drawer", "cabinet", "tray", "ball", "block")


@dataclass(frozen=True)
class TinySize:
    """The widths and depths of a Qwen2.5-VL-architecture model: a tiny preset (speeds on a 2-core CPU in
    docs/models.md) or a published checkpoint's (agent_node/shaped_model.py)."""

    hidden_size: int = field(metadata={"help": "text decoder width"})
    num_layers: int = field(metadata={"help": "text decoder layers"})
    num_heads: int = field(metadata={"help": "text attention heads (head_dim = hidden_size / num_heads)"})
    num_kv_heads: int = field(metadata={"help": "text key/value heads (grouped-query attention)"})
    intermediate_size: int = field(metadata={"help": "text MLP width"})
    vision_hidden_size: int = field(metadata={"help": "ViT width"})
    vision_depth: int = field(metadata={"help": "ViT blocks; the last one uses full attention"})
    vision_heads: int = field(metadata={"help": "ViT attention heads"})
    vision_intermediate_size: int = field(metadata={"help": "ViT MLP width"})


SIZES = {
    "xs": TinySize(128, 2, 4, 2, 512, 64, 1, 2, 128),
    "s": TinySize(256, 4, 4, 2, 1024, 128, 2, 4, 256),
    "m": TinySize(512, 6, 8, 4, 2048, 256, 2, 4, 512),
}


@dataclass
class TinyModelConfig:
    """What `era model init` builds; written to era_tiny_model.json beside the weights."""

    size: str = field(default="s", metadata={"help": f"size preset, one of {sorted(SIZES)}"})
    image_size: int = field(default=112, metadata={
        "help": "images are resized to about image_size^2 pixels (a multiple of 28), which sets how many "
                "image tokens a prompt holds"})
    seed: int = field(default=0, metadata={"help": "seed of the weight initialisation"})
    family: str = field(default=QWEN.name, metadata={
        "help": f"VLM family: {', '.join(FAMILIES)} (the embedded default is {QWEN.name}; the others are for the "
                "family tests)"})
    vocab_size: int = field(default=2048, metadata={"help": "BPE vocabulary size, special tokens included"})
    corpus_samples: int = field(default=4000, metadata={
        "help": "synthetic prompt/response samples the tokenizer is trained on (corpus seed is fixed)"})
    max_position_embeddings: int = field(default=8192, metadata={
        "help": "longest prompt + response the model is meant for (room for an EB-ALFRED system prompt with "
                "its whole skill set)"})


# --------------------------------------------------------------------------------------------------
# Tokenizer corpus: deterministic synthetic text in the formats the policy reads and writes.

def _skill_set(rng: random.Random) -> list[Skill]:
    names = [skill_name(verb) for verb in SKILL_NAMES if not skill_takes_object(verb)]
    for obj in rng.sample(ALFRED_OBJECTS, 24):
        names += [skill_name(verb, obj) for verb in SKILL_NAMES if skill_takes_object(verb)]
    return [Skill(i, name) for i, name in enumerate(names)]


def _coords(rng: random.Random) -> list[int]:
    return [rng.randint(*POSITION_RANGE) for _ in range(3)]


def _low_action(rng: random.Random) -> list[int]:
    return _coords(rng) + [rng.randint(*ANGLE_RANGE) for _ in range(3)] + [rng.randint(0, 1)]


def _object_name(rng: random.Random) -> str:
    return f"{rng.choice(COLORS)} {rng.choice(SHAPES)}"


def _instruction(rng: random.Random, level: str) -> str:
    if level == LOW:
        a, b = _object_name(rng), _object_name(rng)
        return rng.choice([f"Pick up the {a} and place it into the {b}.", f"Stack the {a} on top of the {b}.",
                           f"Put the {a} to the left of the {b}.", f"Move the {a} next to the {b}.",
                           f"Wipe the table with the {a}.", f"Put the {a} into the shape sorter.",
                           f"Pick up the object that looks like a {rng.choice(SHAPES)} and place it into "
                           f"the {b}."])
    a, b = rng.sample(ALFRED_OBJECTS, 2)
    return rng.choice([f"Put a clean {a} in the {b}.", f"Place a heated {a} on the {b}.",
                       f"Put a sliced {a} in the {b}.", f"Examine the {a} under the {b}.",
                       f"Put two {a}s on the {b}.", f"Place a cold {a} on the {b}.",
                       f"Pick up the {a} and put it in the {b}."])


def _thought_and_action(rng: random.Random, level: str, skills: list[Skill]) -> tuple[str, str]:
    if level == LOW:
        seen = ", ".join(f"a {_object_name(rng)} at {_coords(rng)}" for _ in range(rng.randint(1, 5)))
        visual = f"From left to right, I can see {seen}."
        plan = [_low_action(rng) for _ in range(rng.randint(1, 4))]
        action = format_vector_action(plan[0])
        steps = " ".join(f"{i + 1}. Move the gripper to {p[:3]} with the gripper {'open' if p[6] else 'closed'}."
                         for i, p in enumerate(plan))
    else:
        seen = ", ".join(f"a {rng.choice(ALFRED_OBJECTS)}" for _ in range(rng.randint(1, 4)))
        visual = f"I can see {seen} on the {rng.choice(ALFRED_OBJECTS)}."
        plan = rng.sample(skills, rng.randint(1, 4))
        action = format_skill_action(plan[0].id, plan[0].name)
        steps = " ".join(f"{i + 1}. {s.name}." for i, s in enumerate(plan))
    reasoning = rng.choice([
        "This is the first step in the episode, I should follow the plan step by step.",
        "The last action failed, so I need to reconsider the position of the target object.",
        "I am in the middle of the last plan and will continue carrying it out.",
        "The object is already in my hand, so next I need to move to the receptacle."])
    return format_thought(ThoughtFields(visual_description=visual, reasoning_and_reflection=reasoning,
                                        language_plan=steps)), action


def sample_dialogue(rng: random.Random, level: str) -> tuple[str, str, str]:
    """A synthetic (system, user, response) triple of one level, laid out exactly as the agent's."""
    skills = _skill_set(rng)
    history = []
    for step in range(rng.randint(0, 2)):
        thought, action = _thought_and_action(rng, level, skills)
        feedback = rng.choice(["Last action executed successfully.", "Last action is invalid.",
                               f"Last action failed: reward {rng.choice([-0.5, 0, 1])}."])
        history.append(prompts.history_entry(step, thought, action, feedback))
    info = None
    if level == LOW:
        objects = [ObjectState(name=f"object_{i}", type=rng.choice(SHAPES), color=rng.choice(COLORS),
                               grid=tuple(_coords(rng))) for i in range(rng.randint(2, 6))]
        info = prompts.additional_info(objects)
    user = prompts.user_prompt(_instruction(rng, level), history, info)
    response = format_response(*_thought_and_action(rng, level, skills))
    return prompts.system_prompt(level, skills if level == HIGH else None), user, response


def _render_chat(messages: list[dict]) -> str:
    """The text CHAT_TEMPLATE makes of a conversation, rendered by transformers' own renderer (the one
    apply_chat_template uses), so the corpus cannot drift from the layout the model is prompted with."""
    return render_jinja_template([messages], chat_template=CHAT_TEMPLATE)[0][0]


def tokenizer_corpus(samples: int, seed: int = 0) -> list[str]:
    """Chat-formatted dialogues of both levels; the same text for the same arguments and code."""
    rng = random.Random(seed)
    texts = []
    for i in range(samples):
        level = (LOW, HIGH)[i % 2]
        system, user, response = sample_dialogue(rng, level)
        head = {"role": "system", "content": system}
        text = _render_chat([head, {"role": "user", "content": [{"type": "image"}, {"type": "text", "text": user}]},
                             {"role": "assistant", "content": response}])
        # System prompts are few and long: include each of the first few once, not thousands of times.
        texts.append(text if i < 8 else text.removeprefix(_render_chat([head])))
    # Every integer an action can hold, so each is guaranteed enough counts to become one token.
    texts += [" ".join(str(n) for n in range(MAX_INTEGER_TOKEN + 1))] * 50
    return texts


def build_tokenizer(cfg: TinyModelConfig) -> PreTrainedTokenizerFast:
    """Byte-level BPE in Qwen's layout (special tokens first, atomic, kept by decode)."""
    tok = Tokenizer(BPE())
    tok.normalizer = normalizers.NFC()
    tok.pre_tokenizer = pre_tokenizers.Sequence([
        pre_tokenizers.Split(Regex(PRETOKENIZE_REGEX), behavior="isolated"),
        pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)])
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(vocab_size=cfg.vocab_size, special_tokens=list(SPECIAL_TOKENS),
                                  initial_alphabet=pre_tokenizers.ByteLevel.alphabet(), show_progress=False)
    tok.train_from_iterator(tokenizer_corpus(cfg.corpus_samples), trainer=trainer)
    wrapped = PreTrainedTokenizerFast(
        tokenizer_object=tok, bos_token=None, eos_token=EOS, pad_token=PAD, unk_token=None,
        extra_special_tokens=[t for t in SPECIAL_TOKENS if t not in (EOS, PAD)],
        image_token=IMAGE_TOKEN,  # named, so a processor can find the image placeholder by itself
        model_max_length=cfg.max_position_embeddings)
    wrapped.chat_template = CHAT_TEMPLATE
    split = [n for n in range(MAX_INTEGER_TOKEN + 1) if len(wrapped.encode(str(n))) != 1]
    if split:
        raise RuntimeError(f"integers {split} are not single tokens; raise vocab_size ({cfg.vocab_size})")
    return wrapped


# --------------------------------------------------------------------------------------------------
# Model and processor.

def mrope_section(head_dim: int) -> list[int]:
    """Split head_dim/2 rotary frequencies over (time, height, width) in Qwen2.5-VL's 2:3:3 ratio."""
    half = head_dim // 2
    t = half // 4
    h = (half - t) // 2
    return [t, h, half - t - h]


def model_config(cfg: TinyModelConfig, tokenizer: PreTrainedTokenizerFast) -> Qwen2_5_VLConfig:
    return qwen_config(SIZES[cfg.size], tokenizer, len(tokenizer), cfg.max_position_embeddings)


def qwen_config(size: TinySize, tokenizer: PreTrainedTokenizerFast, vocab_size: int, max_positions: int,
                rope_theta: float = 10000.0, **extra) -> Qwen2_5_VLConfig:
    """A Qwen2.5-VL config of these sizes on this tokenizer's special tokens (the last ViT block full
    attention); ``extra`` goes to the config as it is (dtype, say)."""
    ids = tokenizer.convert_tokens_to_ids
    return Qwen2_5_VLConfig(
        text_config={
            "vocab_size": vocab_size, "hidden_size": size.hidden_size,
            "intermediate_size": size.intermediate_size, "num_hidden_layers": size.num_layers,
            "num_attention_heads": size.num_heads, "num_key_value_heads": size.num_kv_heads,
            "max_position_embeddings": max_positions,
            "rope_parameters": {"rope_type": "default", "rope_theta": rope_theta,
                                "mrope_section": mrope_section(size.hidden_size // size.num_heads)},
            "bos_token_id": None, "eos_token_id": ids(EOS), "pad_token_id": ids(PAD)},
        vision_config={
            "depth": size.vision_depth, "hidden_size": size.vision_hidden_size,
            "intermediate_size": size.vision_intermediate_size, "num_heads": size.vision_heads,
            "out_hidden_size": size.hidden_size, "fullatt_block_indexes": [size.vision_depth - 1]},
        image_token_id=ids("<|image_pad|>"), video_token_id=ids("<|video_pad|>"),
        vision_start_token_id=ids("<|vision_start|>"), vision_end_token_id=ids("<|vision_end|>"),
        tie_word_embeddings=True, **extra)


PATCH = 14   # the vision patch of every tiny family: a 112 px image is 8 x 8 patches


def llama_text_config(cfg: TinyModelConfig, tokenizer: PreTrainedTokenizerFast) -> dict:
    size = SIZES[cfg.size]
    ids = tokenizer.convert_tokens_to_ids
    return {"model_type": "llama", "vocab_size": len(tokenizer), "hidden_size": size.hidden_size,
            "intermediate_size": size.intermediate_size, "num_hidden_layers": size.num_layers,
            "num_attention_heads": size.num_heads, "num_key_value_heads": size.num_kv_heads,
            "max_position_embeddings": cfg.max_position_embeddings, "tie_word_embeddings": True,
            "bos_token_id": None, "eos_token_id": ids(EOS), "pad_token_id": ids(PAD)}


def vision_sizes(cfg: TinyModelConfig) -> dict:
    size = SIZES[cfg.size]
    return {"hidden_size": size.vision_hidden_size, "intermediate_size": size.vision_intermediate_size,
            "num_hidden_layers": max(size.vision_depth, 2), "num_attention_heads": size.vision_heads,
            "image_size": cfg.image_size, "patch_size": PATCH}


def other_family(cfg: TinyModelConfig, tokenizer: PreTrainedTokenizerFast):
    """(model, processor) of a tiny Idefics3 or LLaVA folder on the tiny tokenizer."""
    if cfg.family == IDEFICS3.name:
        tokenizer.add_special_tokens({"extra_special_tokens": list(smolvlm.IMAGE_TOKENS)},
                                     replace_extra_special_tokens=False)
        config = Idefics3Config(text_config=llama_text_config(cfg, tokenizer), vision_config=vision_sizes(cfg),
                                scale_factor=smolvlm.SCALE_FACTOR, tie_word_embeddings=True,
                                image_token_id=tokenizer.convert_tokens_to_ids("<image>"))
        processor = smolvlm.build_processor(tokenizer, cfg.image_size, PATCH)
        return Idefics3ForConditionalGeneration(config), processor
    tokenizer.add_special_tokens({"extra_special_tokens": list(LLAVA.vision_tokens)},
                                 replace_extra_special_tokens=False)
    tokenizer.image_token = "<image>"   # the processor takes the placeholder the tokenizer names
    config = LlavaConfig(text_config=llama_text_config(cfg, tokenizer), vision_config=CLIPVisionConfig(
        **vision_sizes(cfg)).to_dict(), image_token_id=tokenizer.convert_tokens_to_ids("<image>"),
        vision_feature_layer=-1, vision_feature_select_strategy="default", tie_word_embeddings=True)
    side = {"shortest_edge": cfg.image_size}
    image_processor = LlavaImageProcessorPil(size=side, crop_size={"height": cfg.image_size, "width": cfg.image_size})
    processor = LlavaProcessor(image_processor=image_processor, tokenizer=tokenizer, patch_size=PATCH,
                               vision_feature_select_strategy="default", num_additional_image_tokens=1,
                               chat_template=smolvlm.CHAT_TEMPLATE, image_token="<image>")
    return LlavaForConditionalGeneration(config), processor


def build_processor(tokenizer: PreTrainedTokenizerFast, image_size: int) -> PaddleOCRVLProcessor:
    pixels = image_size * image_size
    image_processor = Qwen2VLImageProcessorPil(size={"shortest_edge": pixels, "longest_edge": pixels},
                                               patch_size=14, temporal_patch_size=2, merge_size=2)
    return PaddleOCRVLProcessor(image_processor=image_processor, tokenizer=tokenizer, chat_template=CHAT_TEMPLATE)


def init_tiny_model(out_dir: str | os.PathLike, size: str = "s", image_size: int = 112, seed: int = 0,
                    **overrides) -> Path:
    """Build the tiny default into out_dir (weights, tokenizer, processor, generation config)."""
    cfg = TinyModelConfig(size=size, image_size=image_size, seed=seed, **overrides)
    if cfg.size not in SIZES:
        raise ValueError(f"unknown size {cfg.size!r}; choose one of {sorted(SIZES)}")
    if cfg.family not in FAMILIES:
        raise ValueError(f"unknown family {cfg.family!r}; choose one of {', '.join(FAMILIES)}")
    out = Path(out_dir)
    tokenizer = build_tokenizer(cfg)
    torch.manual_seed(cfg.seed)
    if cfg.family == QWEN.name:
        model, processor = Qwen2_5_VLForConditionalGeneration(model_config(cfg, tokenizer)), \
            build_processor(tokenizer, cfg.image_size)
    else:
        model, processor = other_family(cfg, tokenizer)
    model.eval()
    # Explicit, so generation never inherits library defaults that differ between versions.
    model.generation_config = GenerationConfig(bos_token_id=None, eos_token_id=tokenizer.eos_token_id,
                                               pad_token_id=tokenizer.pad_token_id)
    model.save_pretrained(out)
    processor.save_pretrained(out)
    (out / "era_tiny_model.json").write_text(json.dumps(asdict(cfg), indent=2) + "\n")
    return out
