"""Hugging Face backend: any folder that `AutoModelForImageTextToText` + `AutoProcessor` open, Qwen2.5-VL
(the paper's; the tiny default and Qwen2.5-VL-3B alike), SmolVLM / Idefics3 (the pretrained default) and
LLaVA.

One code path for all, so what is tested on the tiny models on a CPU is what runs on a GPU with a real
one: the folder's own chat template, image processor and tokenizer, the same decode and the same
log-probs; what differs between families is in agent_node.families. Only stock transformers classes load
a folder, so the folders this backend writes open in a user's own script with the same Auto classes.
"""
from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import PIL.Image  # noqa: F401  (Pillow: the only image backend without torchvision; fail here, clearly)
import torch
from transformers import (AutoModelForImageTextToText, AutoProcessor, AutoTokenizer, BatchFeature, GenerationConfig,
                          PaddleOCRVLProcessor)

from agent_node.families import QWEN, family_of
from agent_node.policy import Generation, Policy, Prompt, SamplingOptions, sampling_logprobs
from era_ros.agent_framework.response import SPECIAL_TOKENS as ERA_TOKENS
from era_ros.errors import InputError

DTYPES = {"float32": torch.float32, "bfloat16": torch.bfloat16, "float16": torch.float16}
IMAGE_TOKEN = QWEN.vision_tokens[0]   # Qwen2.5-VL's image placeholder
# A batch's per-token inputs, which a response appended to a prompt extends; every other input is per image.
TOKEN_INPUTS = ("input_ids", "attention_mask", "mm_token_type_ids", "token_type_ids")


def load_processor(folder: str | Path) -> PaddleOCRVLProcessor:
    """Qwen2.5-VL's image and text processing, without its video processor.

    `Qwen2_5_VLProcessor` always loads a video processor, and every transformers video processor needs
    torchvision, whose PyPI wheels are CUDA builds that cannot load next to the CPU torch.
    `PaddleOCRVLProcessor` is the stock processor with Qwen2-VL's image rule (one placeholder per merged
    patch of `image_grid_thw`) and no video processor, so a folder saved with it opens with plain
    `AutoProcessor`. It takes the placeholder from the tokenizer, which a stock Qwen2.5-VL checkpoint does
    not name: naming it here loads both kinds of folder the same way.
    """
    tokenizer = AutoTokenizer.from_pretrained(folder, image_token=IMAGE_TOKEN)
    return PaddleOCRVLProcessor.from_pretrained(folder, tokenizer=tokenizer)


@dataclass
class HFPolicyConfig:
    model: str = field(default="", metadata={
        "help": "VLM checkpoint folder (save_pretrained layout): one made by `era model init`, or a local copy of "
                "Qwen2.5-VL-3B-Instruct, a SmolVLM or a LLaVA checkpoint; nothing is downloaded"})
    device: str = field(default="auto", metadata={"help": "torch device: cpu, cuda, cuda:1, ... (auto: cuda if "
                                                          "available, else cpu)"})
    dtype: str = field(default="auto", metadata={
        "help": f"weight dtype: {', '.join(DTYPES)} or auto (the checkpoint's own; float32 on cpu)"})
    attn_implementation: str = field(default="sdpa", metadata={
        "help": "attention kernel passed to from_pretrained: sdpa, eager, flash_attention_2"})
    freeze_vision: bool = field(default=False, metadata={
        "help": "freeze the vision tower (ViT and merger), as ERA does in both training stages"})
    add_era_tokens: bool = field(default=True, metadata={
        "help": "add the four ERA tags as special tokens when the checkpoint lacks them (a stock Qwen "
                "model before EPL), growing the embeddings if needed; never where the folder's config says "
                "era_tags: text (the pretrained default writes them as plain text)"})


class CheckpointError(InputError):
    """A model folder that cannot be loaded as it is (missing or damaged files), named with the file."""


def check_checkpoint(folder: str | Path) -> None:
    """Refuse a folder whose weights are missing, truncated or pickled before transformers reads it (its
    own errors name neither the file nor the cause)."""
    from safetensors import SafetensorError, safe_open

    folder = Path(folder)
    if not (folder / "config.json").is_file():
        raise CheckpointError(f"{folder}: no config.json (not a save_pretrained folder)")
    index = folder / "model.safetensors.index.json"
    if index.is_file():
        try:
            shards = sorted(set(json.loads(index.read_text())["weight_map"].values()))
        except (ValueError, KeyError) as exc:
            raise CheckpointError(f"{index}: unreadable shard index ({exc})") from exc
    else:
        shards = ["model.safetensors"]
    for name in shards:
        path = folder / name
        if not path.is_file():
            pickled = sorted(p.name for p in folder.glob("*.bin"))
            hint = f" (only pickled weights {', '.join(pickled)}: convert them to safetensors)" if pickled else ""
            raise CheckpointError(f"{path}: missing{hint}")
        try:
            with safe_open(str(path), framework="pt"):
                pass
        except (SafetensorError, OSError) as exc:
            raise CheckpointError(f"{path}: truncated or not a safetensors file ({exc})") from exc


class HFPolicy(Policy):
    def __init__(self, cfg: HFPolicyConfig):
        if not cfg.model or not Path(cfg.model).is_dir():
            raise CheckpointError(f"model folder {cfg.model!r} not found (create one with `era model init DIR`)")
        check_checkpoint(cfg.model)
        self.cfg = cfg
        self.family = family_of(cfg.model)
        self.device = torch.device(("cuda" if torch.cuda.is_available() else "cpu") if cfg.device == "auto"
                                   else cfg.device)
        if self.device.type == "cpu":
            # Denormal floats (random-init and early-training weights) slow CPU matmuls badly (docs/models.md).
            torch.set_flush_denormal(True)
        dtype = DTYPES[cfg.dtype] if cfg.dtype != "auto" else (torch.float32 if self.device.type == "cpu" else "auto")
        self.processor = load_processor(cfg.model) if self.family is QWEN else AutoProcessor.from_pretrained(cfg.model)
        self.model = AutoModelForImageTextToText.from_pretrained(
            cfg.model, dtype=dtype, attn_implementation=cfg.attn_implementation).to(self.device).eval()
        if cfg.add_era_tokens and getattr(self.model.config, "era_tags", "special") != "text":
            self._ensure_era_tokens()
        if cfg.freeze_vision:
            self.freeze_vision()
        self.eos_ids = self._eos_ids()
        # A response holding an image placeholder cannot be fed back (the processor would look for an image
        # for it), so a barely trained model must never sample one: generation and re-scoring drop them. Nor
        # the embedding rows past the tokenizer (Qwen pads its vocabulary; a shaped model's tokenizer is tiny),
        # which no text decodes to.
        self.suppressed = [i for i in self.tokenizer.convert_tokens_to_ids(list(self.family.vision_tokens))
                           if i is not None and i != self.tokenizer.unk_token_id]
        self.suppressed += range(len(self.tokenizer), self.model.get_output_embeddings().out_features)

    @property
    def tokenizer(self):
        return self.processor.tokenizer

    def _ensure_era_tokens(self) -> None:
        tok = self.tokenizer
        missing = [t for t in ERA_TOKENS if t not in tok.get_vocab()]
        if not missing:
            return
        tok.add_special_tokens({"extra_special_tokens": missing}, replace_extra_special_tokens=False)
        if len(tok) > self.model.get_input_embeddings().num_embeddings:
            self.model.resize_token_embeddings(len(tok))

    def _eos_ids(self) -> list[int]:
        eos = self.model.generation_config.eos_token_id
        eos = self.tokenizer.eos_token_id if eos is None else eos
        return [eos] if isinstance(eos, int) else list(eos)

    def vision_parameters(self) -> list[torch.nn.Parameter]:
        """The vision encoder's and the projector's parameters (each once: Qwen2.5-VL's merger is inside
        its encoder)."""
        seen = {id(p): p for module in (self.family.encoder(self.model), self.family.projector(self.model))
                for p in module.parameters()}
        return list(seen.values())

    def freeze_vision(self, train_merger: bool = False) -> int:
        """Stop gradients into the vision tower; returns how many parameters were frozen.

        train_merger keeps the projector (Qwen2.5-VL's patch merger, Idefics3's connector) trainable.
        """
        keep = {id(p) for p in self.family.projector(self.model).parameters()} if train_merger else set()
        frozen = 0
        for p in self.vision_parameters():
            if id(p) not in keep:
                p.requires_grad_(False)
                frozen += p.numel()
        return frozen

    def _chat_text(self, prompt: Prompt) -> str:
        image = [{"type": "image"}] if prompt.image is not None else []
        messages = [{"role": "system", "content": prompt.system},
                    {"role": "user", "content": image + [{"type": "text", "text": prompt.user}]}]
        return self.processor.apply_chat_template(messages, add_generation_prompt=True, tokenize=False)

    def build_inputs(self, prompt: Prompt, response_ids: Sequence[int] = ()) -> BatchFeature:
        """A prompt without an image (text-only prior data such as OpenO1-SFT) gets the same layout minus
        the image block."""
        images = {"images": self.family.batch_images([prompt.image])} if prompt.image is not None else {}
        inputs = self.processor(text=[self._chat_text(prompt)], return_tensors="pt", **images)
        if len(response_ids):
            response = torch.as_tensor(list(response_ids), dtype=inputs["input_ids"].dtype)[None]
            inputs["input_ids"] = torch.cat([inputs["input_ids"], response], dim=1)
            inputs["attention_mask"] = torch.cat([inputs["attention_mask"], torch.ones_like(response)], dim=1)
            for key in TOKEN_INPUTS[2:]:   # text positions (Qwen2.5-VL's 3-D rotary positions need them)
                if key in inputs:
                    inputs[key] = torch.cat([inputs[key], torch.zeros_like(response)], dim=1)
        return inputs.to(self.device)

    def build_batch_inputs(self, prompts: Sequence[Prompt]) -> BatchFeature:
        """Several prompts left-padded into one batch, so generation appends every row at the same column.
        Either every prompt has an image or none has (the processor takes one list of images)."""
        with_image = {p.image is not None for p in prompts}
        if len(with_image) != 1:
            raise ValueError("a batch mixes prompts with and without an image")
        images = {"images": self.family.batch_images([p.image for p in prompts])} if with_image == {True} else {}
        tokenizer = self.tokenizer
        side, tokenizer.padding_side = tokenizer.padding_side, "left"
        try:
            inputs = self.processor(text=[self._chat_text(p) for p in prompts], padding=True, return_tensors="pt",
                                    **images)
        finally:
            tokenizer.padding_side = side
        return inputs.to(self.device)

    def _generation_config(self, options: SamplingOptions) -> GenerationConfig:
        # Every processor set explicitly: unset fields are filled from the checkpoint's generation_config
        # (Qwen2.5-VL-Instruct ships top_k=1, repetition_penalty=1.05), and the recorded log-probs would
        # no longer describe the distribution the trainer assumes. Warpers only act when sampling.
        warpers = {"temperature": options.temperature, "top_p": options.top_p, "top_k": 0, "min_p": None,
                   "typical_p": 1.0} if not options.greedy else {}
        return GenerationConfig(
            max_new_tokens=options.max_new_tokens, do_sample=not options.greedy, repetition_penalty=1.0,
            no_repeat_ngram_size=0, eos_token_id=self.eos_ids, pad_token_id=self.tokenizer.pad_token_id,
            suppress_tokens=self.suppressed, return_dict_in_generate=True, output_scores=True, **warpers)

    def generate(self, prompt: Prompt, options: SamplingOptions | None = None) -> Generation:
        return self.generate_batch([prompt], options)[0]

    @torch.no_grad()
    def generate_batch(self, prompts: Sequence[Prompt], options: SamplingOptions | None = None) -> list[Generation]:
        """One response per prompt, all rows generated together (one forward per token for the batch);
        each row's tokens end at its own end-of-turn token, and its log-probs are those it was drawn with."""
        options = options or SamplingOptions()
        inputs = self.build_batch_inputs(prompts)
        n_prompt = inputs["input_ids"].shape[1]
        if options.seed is not None:
            torch.manual_seed(options.seed)
        start = time.perf_counter()
        out = self.model.generate(**inputs, generation_config=self._generation_config(options))
        seconds = time.perf_counter() - start
        # `scores` are the logits after the warpers, i.e. the distribution each token was drawn from.
        logprobs = torch.stack(out.scores, dim=1).float().log_softmax(-1)
        generations = []
        for row in range(len(prompts)):
            ids = out.sequences[row, n_prompt:].tolist()
            ends = [i for i, t in enumerate(ids) if t in self.eos_ids]
            ids = ids[:ends[0] + 1] if ends else ids   # after its end-of-turn token a row is only padding
            steps = torch.arange(len(ids), device=logprobs.device)
            row_logprobs = logprobs[row, steps, torch.as_tensor(ids, dtype=torch.long, device=logprobs.device)]
            generations.append(Generation(text=self.decode(ids), token_ids=ids, logprobs=row_logprobs.tolist(),
                                          prompt_tokens=int(inputs["attention_mask"][row].sum()), seconds=seconds))
        return generations

    def decode(self, token_ids: Sequence[int]) -> str:
        """Response text as the parser expects it: every special token kept (the ERA tags are special
        tokens), except the end-of-turn token that stopped generation."""
        ids = list(token_ids)
        if ids and ids[-1] in self.eos_ids:
            ids = ids[:-1]
        return self.tokenizer.decode(ids, skip_special_tokens=False, clean_up_tokenization_spaces=False)

    def response_logprobs(self, prompt: Prompt, token_ids: Sequence[int], temperature: float = 1.0,
                          top_p: float = 1.0) -> torch.Tensor:
        """Re-score a response in one forward pass (with gradients unless the caller disables them)."""
        return self.score_response(prompt, token_ids, temperature, top_p)[0]

    def score_response(self, prompt: Prompt, token_ids: Sequence[int], temperature: float = 1.0,
                       top_p: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
        """Log-probs of the response tokens under the sampling distribution, and the logits they come
        from divided by the temperature (what PPO's entropy bonus reads), from one forward pass."""
        inputs = self.build_inputs(prompt, token_ids)
        logits = self.model(**inputs).logits[0, -len(token_ids) - 1:-1]
        ids = torch.as_tensor(list(token_ids), device=logits.device)
        scaled = logits.float() / temperature if temperature > 0 else logits.float()
        return sampling_logprobs(logits, ids, temperature, top_p, self.suppressed), scaled

    def save_pretrained(self, out_dir: str | Path, state_dict: dict | None = None) -> None:
        """Write a folder that HFPolicy loads back (weights, tokenizer with any added tags, processor);
        ``state_dict`` replaces the model's own (a sharded model's weights, gathered)."""
        self.model.save_pretrained(out_dir, state_dict=state_dict)
        self.processor.save_pretrained(out_dir)
