"""What a training run needs per GPU before it starts: weights, gradients, optimizer state, activations and
the rollout's KV cache, for the actor and the critic, under each strategy (DDP, FSDP, LoRA).

The model is built on the meta device from its config.json (no weights are read, a 3B folder plans in a
second), so the counts are exact; the bytes follow from how this project trains:
- bf16 autocast over float32 parameters (DDP) or FSDP2's mixed precision (float32 shards, bf16 all-gathered
  for compute, float32 gradient reduction); AdamW keeps two float32 moments per trainable parameter;
- ERA freezes the vision encoder and trains its projector and the language model;
- activations are the tensors autograd saves for the backward, counted per token and layer from the HF
  Llama / Qwen2 decoder under bf16 autocast (tests/trainer/run/test_memory_plan.py checks the sum against
  the bytes a real step saves on this CPU); under autocast each matmul's bf16 weight copy is saved too;
- the loss keeps float32 log-probabilities over the vocabulary for the response tokens only.
What it leaves out: the CUDA context and allocator slack (budget 1-2 GiB a GPU) and the transient buffers of
one layer's backward.
"""
from __future__ import annotations

from dataclasses import dataclass, field

GIB = 2 ** 30
STRATEGIES = ("ddp", "fsdp")
LORA_TARGETS = ("q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj")


@dataclass
class PlanConfig:
    model: str = field(default="", metadata={"help": "model folder (its config.json is read, not its weights)"})
    shape: str = field(default="", metadata={
        "help": "or a published checkpoint's shape at full depth, e.g. qwen2.5-vl-3b (agent_node/shaped_model.py)"})
    gpus: int = field(default=1, metadata={"help": "GPUs the run is spread over (data-parallel processes)"})
    gpu_memory_gib: float = field(default=80.0, metadata={"help": "memory of one GPU, GiB"})
    lora_rank: int = field(default=0, metadata={
        "help": "LoRA rank on the language model's linear layers (0: full fine-tuning); the base weights are then "
                "frozen and held in bf16"})
    micro_batch_size: int = field(default=1, metadata={"help": "samples per forward pass and GPU"})
    seq_length: int = field(default=4096, metadata={"help": "tokens per sample (prompt + response)"})
    response_tokens: int = field(default=512, metadata={"help": "tokens per sample the loss scores"})
    rollout_batch: int = field(default=8, metadata={"help": "responses generated together per GPU (KV cache)"})
    gradient_checkpointing: bool = field(default=False, metadata={
        "help": "recompute each decoder layer in the backward (era train epl --gradient-checkpointing): only the "
                "layers' inputs are kept, plus one layer's activations while it is recomputed"})
    freeze_vision: bool = field(default=True, metadata={"help": "freeze the vision encoder, as ERA does"})
    reference: bool = field(default=True, metadata={"help": "PPO keeps a frozen reference model for the KL term"})


@dataclass(frozen=True)
class Counts:
    """Parameter counts and the text model's sizes, from the config alone."""

    total: int
    vision: int          # the encoder without its projector
    projector: int
    embedding: int       # input embedding (tied to the head, or the head counted in text)
    text_layer: int      # one decoder layer
    matmul_layer: int    # one decoder layer's linear weights (autocast saves a bf16 copy of each)
    head_matmul: int     # the output projection's weight
    layers: int
    hidden: int
    intermediate: int
    heads: int
    kv_dim: int          # key/value heads x head size
    head_dim: int
    vocab: int
    lora_per_layer: dict  # rank 1 LoRA parameters of one layer (multiply by the rank)


def count_parameters(model_dir: str = "", shape: str = "") -> Counts:
    import torch
    from transformers import AutoConfig, AutoModelForImageTextToText

    from agent_node.families import FAMILIES

    if shape:
        from agent_node import tiny_model
        from agent_node.shaped_model import SHAPES, ShapedModelConfig, shaped_config

        if shape not in SHAPES:
            raise ValueError(f"unknown shape {shape!r}; choose one of {', '.join(sorted(SHAPES))}")
        tokenizer = tiny_model.build_tokenizer(tiny_model.TinyModelConfig())
        config = shaped_config(ShapedModelConfig(shape=shape, layers=SHAPES[shape].size.num_layers), tokenizer)
        config.vision_config.depth = SHAPES[shape].size.vision_depth
    else:
        config = AutoConfig.from_pretrained(model_dir)
    family = FAMILIES[config.model_type]
    with torch.device("meta"):
        model = AutoModelForImageTextToText.from_config(config)
    text = config.get_text_config()
    projector = {id(p): p.numel() for p in family.projector(model).parameters()}
    vision = sum(p.numel() for p in family.encoder(model).parameters() if id(p) not in projector)
    layer = next(m for name, m in model.named_modules() if name.endswith("layers.0") and "vision" not in name
                 and "visual" not in name)
    linears = {name: m for name, m in layer.named_modules() if isinstance(m, torch.nn.Linear)}
    head = model.get_output_embeddings()
    head_dim = getattr(text, "head_dim", None) or text.hidden_size // text.num_attention_heads
    return Counts(
        total=sum(p.numel() for p in model.parameters()), vision=vision, projector=sum(projector.values()),
        embedding=model.get_input_embeddings().weight.numel(),
        text_layer=sum(p.numel() for p in layer.parameters()),
        matmul_layer=sum(m.weight.numel() for m in linears.values()), head_matmul=head.weight.numel(),
        layers=text.num_hidden_layers, hidden=text.hidden_size, intermediate=text.intermediate_size,
        heads=text.num_attention_heads, kv_dim=text.num_key_value_heads * head_dim, head_dim=head_dim,
        vocab=head.out_features,
        lora_per_layer={n.rsplit(".", 1)[-1]: m.in_features + m.out_features for n, m in linears.items()
                        if n.rsplit(".", 1)[-1] in LORA_TARGETS})


def activation_bytes(c: Counts, tokens: int, scored: int, weight_copies: bool, head: bool = True,
                     checkpointing: bool = False) -> int:
    """Bytes autograd saves for one forward of ``tokens`` tokens (``scored`` of them in the loss).

    Per token and decoder layer, under bf16 autocast over float32 weights: the float32 residual input and
    normalised output of both RMSNorms (16 h), the bf16 inputs of the q, k, v, gate and up projections
    (10 h), q and the attention output (4 h), k and v (4 kv), SDPA's float32 log-sum-exp (4 heads), and the
    MLP's gate, up, activation and product (8 i). Once per token: the final norm (8 h), rotary cos and sin
    (8 head_dim), the head's bf16 input (2 h) for the scored tokens and their float32 log-probs (4 V).
    Under checkpointing a layer keeps only its float32 input (4 h), and one layer at a time holds the rest
    (its weight copies included)."""
    per_token_layer = 30 * c.hidden + 8 * c.intermediate + 4 * c.kv_dim + 4 * c.heads + 8
    per_token = 8 * c.hidden + 8 * c.head_dim + 8
    layers = c.layers * 4 * c.hidden + per_token_layer if checkpointing else c.layers * per_token_layer
    total = tokens * (layers + per_token) + scored * (2 * c.hidden + 4 * c.vocab)
    if weight_copies:
        total += 2 * ((1 if checkpointing else c.layers) * c.matmul_layer + (c.head_matmul if head else 0))
    return total


def model_bytes(c: Counts, cfg: PlanConfig, strategy: str, value_head: bool = False) -> dict[str, float]:
    """Weights, gradients, optimizer state and activations of one trained model, per GPU."""
    n = cfg.gpus if strategy == "fsdp" else 1
    frozen_vision = c.vision if cfg.freeze_vision else 0
    head = c.hidden + 1 if value_head else 0
    if cfg.lora_rank:
        trainable = cfg.lora_rank * c.layers * sum(c.lora_per_layer.values()) + head + \
            (0 if cfg.freeze_vision else c.vision) + c.projector
        weights = 2 * c.total / n + 4 * trainable / n              # bf16 base, float32 adapters
    else:
        trainable = c.total - frozen_vision + head
        weights = 4 * (c.total + head) / n
        if strategy == "fsdp":   # the bf16 all-gathered copy of the largest unit, and the next one prefetched
            weights += 2 * 2 * max(c.text_layer, c.embedding)
    buckets = strategy == "ddp" and cfg.gpus > 1 and not cfg.lora_rank   # DDP's buckets copy the gradients
    gradients = 4 * trainable / n * (2 if buckets else 1)
    optimizer = 8 * trainable / n
    tokens = cfg.micro_batch_size * cfg.seq_length
    scored = 0 if value_head else cfg.micro_batch_size * cfg.response_tokens   # the critic scores one position
    copies = strategy == "ddp" and not cfg.lora_rank   # FSDP frees the gathered weights after the forward
    activations = activation_bytes(c, tokens, scored, copies, head=not value_head,
                                   checkpointing=cfg.gradient_checkpointing)
    return {"weights": weights, "gradients": gradients, "optimizer": optimizer, "activations": activations}


def kv_cache_bytes(c: Counts, cfg: PlanConfig) -> float:
    """bf16 keys and values of every layer for the rollout batch at full sequence length."""
    return 2 * 2 * c.layers * c.kv_dim * cfg.seq_length * cfg.rollout_batch


def plan(cfg: PlanConfig) -> dict:
    """{counts, epl: {strategy: parts}, ppo: {strategy: parts}} in bytes, with totals and whether they fit."""
    if bool(cfg.model) == bool(cfg.shape):
        raise ValueError("name a model folder (--model) or a checkpoint shape (--shape), one of them")
    c = count_parameters(cfg.model, cfg.shape)
    out = {"counts": {"total": c.total, "vision": c.vision, "projector": c.projector, "layers": c.layers,
                      "trainable_lora": cfg.lora_rank * c.layers * sum(c.lora_per_layer.values())},
           "epl": {}, "ppo": {}}
    limit = cfg.gpu_memory_gib * GIB
    for strategy in STRATEGIES:
        if strategy == "fsdp" and cfg.gpus == 1:
            continue
        actor = model_bytes(c, cfg, strategy)
        epl = {f"actor {k}": v for k, v in actor.items()}
        critic = model_bytes(c, cfg, strategy, value_head=True)
        update = {**epl, **{f"critic {k}": v for k, v in critic.items()}}
        n = cfg.gpus if strategy == "fsdp" else 1
        if cfg.reference:
            update["reference weights"] = 2 * c.total / n
        # The rollout runs between updates: gradients and activations are freed, the KV cache is not yet.
        rollout = {k: v for k, v in update.items() if not k.endswith(("gradients", "activations"))}
        rollout["rollout KV cache"] = kv_cache_bytes(c, cfg)
        ppo = {**update, "rollout KV cache": rollout["rollout KV cache"]}
        ppo_peak = max(sum(update.values()), sum(rollout.values()))
        for name, parts, total in (("epl", epl, sum(epl.values())), ("ppo", ppo, ppo_peak)):
            out[name][strategy] = {"parts": parts, "total": total, "fits": total <= limit}
    return out


def gib(x: float) -> str:
    return f"{x / GIB:.2f}" if x < 10 * GIB else f"{x / GIB:.1f}"


def rows(result: dict, stage: str) -> tuple[list[str], list[list[str]]]:
    """The table of one stage: a row per part, a column per strategy, the total and whether it fits."""
    strategies = list(result[stage])
    parts = list(dict.fromkeys(p for s in strategies for p in result[stage][s]["parts"]))
    table = [[p] + [gib(result[stage][s]["parts"].get(p, 0.0)) for s in strategies] for p in parts]
    table.append(["total (peak)"] + [gib(result[stage][s]["total"]) for s in strategies])
    table.append(["fits"] + ["yes" if result[stage][s]["fits"] else "no" for s in strategies])
    return [f"{stage} per GPU, GiB"] + strategies, table

