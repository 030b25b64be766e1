"""Embodied Prior Learning: supervised fine-tuning of the policy on prior data, stage by stage.

The paper's loss is the negative log-likelihood of the response tokens only, given the prompt. Every sample
is laid out by the policy's own `build_inputs(prompt, response_ids)` (chat template, image tokens, 3-D
rotary inputs), so what is trained is exactly what the agent node later generates from; the labels mask
the prompt and the padding with -100.

The curriculum (trainer.epl.curriculum) is run stage by stage, each a fine-tuning run of its own, as two
successive runs of the paper's recipe would be: a fresh AdamW and a fresh cosine schedule with warm-up,
starting from the weights the previous stage ended with.

The trainer takes `{prior: [Sample]}` from its caller and knows nothing about bags or dataset builders.
It runs unchanged under `torchrun --nproc_per_node N` (DDP; gloo on CPU, nccl on CUDA; only rank 0
writes). `batch_size` is the global batch, so one process and N processes run the same optimisation.
"""
from __future__ import annotations

import math
import random
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch.nn.parallel import DistributedDataParallel
from torch.optim.lr_scheduler import LambdaLR
from tqdm import tqdm
from transformers import get_cosine_schedule_with_warmup

from agent_node.hf_backend import TOKEN_INPUTS, HFPolicy, HFPolicyConfig
from agent_node.policy import Prompt
from era_ros.agent_framework.response import ACTION_END, ACTION_START
from era_ros.errors import InputError
from trainer.run.processes import Processes, init_processes, native_bf16, rng_state, set_rng_state
from trainer.epl.config import EPLConfig
from trainer.epl.curriculum import Stage, resolve_curriculum
from trainer.epl.sample import Sample
from trainer.epl.shared_prefix import SharedPrefixLM
from trainer.run.folder import STATE_FILE, RunFolder
from trainer.run.lora import add_adapters, load_trainable, save_policy
from trainer.run.sharding import (STRATEGIES, full_weights, is_sharded, load_optimizer_state, local_bytes,
                                  no_gradient_sync, norm_value, optimizer_state, shard)
from trainer.run.tensorboard_log import TensorBoardLog, parse_loggers

IGNORE_INDEX = -100  # label of every position the loss skips (prompt, padding); F.cross_entropy's default
CSV_FIELDS = ("step", "stage", "priors", "epoch", "loss", "lr", "grad_norm", "samples", "tokens", "elapsed_s")


@dataclass
class EPLResult:
    steps: int                  # optimizer steps done in total (resumed ones included)
    samples: int                # samples trained on in this invocation, all processes
    seconds: float              # wall time of this invocation's training loop
    first_loss: float           # per-token NLL of the first logged step of the whole run (nan off rank 0)
    final_loss: float           # per-token NLL of the last step (nan off rank 0)
    world_size: int
    out: str
    stopped_early: bool         # time budget reached before the curriculum ended
    strategy: str = "ddp"       # how the processes held the model: ddp (whole copies) or fsdp (shards)
    param_bytes: int = 0        # bytes of parameters this process held (its shards under FSDP)

    @property
    def samples_per_second(self) -> float:
        return self.samples / self.seconds if self.seconds > 0 else 0.0


# ----------------------------------------------------------------------------------------------------
# Samples to model inputs.

def encode_sample(policy: HFPolicy, sample: Sample, max_seq_length: int) -> dict[str, torch.Tensor]:
    """Model inputs and labels of one sample: the prompt as the agent sees it, then the response and the
    end-of-turn token (so the model learns to stop where `generate` stops); only those are labelled."""
    tok = policy.tokenizer
    response_ids = tok.encode(sample.response, add_special_tokens=False) + [tok.eos_token_id]
    inputs = policy.build_inputs(Prompt(sample.system, sample.user, sample.image), response_ids)
    inputs = {k: v.cpu() for k, v in inputs.items()}
    length = inputs["input_ids"].shape[1]
    n_prompt = length - len(response_ids)
    if n_prompt >= max_seq_length:
        raise InputError(f"prompt of sample (prior {sample.prior}, episode {sample.episode_id!r}, step {sample.step})"
                         f" is {n_prompt} tokens, not below max_seq_length {max_seq_length}")
    labels = inputs["input_ids"].clone()
    labels[:, :n_prompt] = IGNORE_INDEX
    inputs["labels"] = labels
    for key in (*TOKEN_INPUTS, "labels"):
        if key in inputs:
            inputs[key] = inputs[key][0, :max_seq_length]
    return inputs


def collate(encoded: Sequence[dict[str, torch.Tensor]], pad_token_id: int) -> dict[str, torch.Tensor]:
    """Right-pad to the longest sample of the batch (not to max_seq_length): padding has attention 0 and
    label -100. The image inputs of the samples that have an image are concatenated in batch order, as
    every family's model matches image features to placeholder tokens in order."""
    longest = max(e["input_ids"].shape[0] for e in encoded)
    pad_values = {"input_ids": pad_token_id, "attention_mask": 0, "mm_token_type_ids": 0, "token_type_ids": 0,
                  "labels": IGNORE_INDEX}
    batch = {key: torch.stack([F.pad(e[key], (0, longest - e[key].shape[0]), value=value) for e in encoded])
             for key, value in pad_values.items() if key in encoded[0]}
    with_images = [e for e in encoded if "pixel_values" in e]
    for key in (k for k in with_images[0] if k not in pad_values) if with_images else ():
        batch[key] = torch.cat([e[key] for e in with_images])   # pixel_values, image_grid_thw, pixel masks
    return batch


# ----------------------------------------------------------------------------------------------------
# Data order: a pure function of (seed, stage, epoch), so a checkpoint only needs the step. The global
# batch of a step does not depend on the number of processes: 1 and N processes train on the same batches.

def epoch_batches(lengths: Sequence[int], stage: int, epoch: int, batch_size: int, world: int, seed: int,
                  group_by_length: bool, prompts: Sequence[int] | None = None) -> list[list[int]]:
    """The global batches of one epoch, as sample indices.

    A random permutation, padded with its own first samples to a multiple of `world` (as DistributedSampler
    pads) so every process gets as many samples. With group_by_length, windows of 16 batches are sorted by
    length before being cut into batches, and the batches then shuffled: a batch holds samples of similar
    length, so little compute goes into padding (a prompt with a long history is much longer than a first step's).
    With ``prompts`` (a system-prompt id per sample) the whole epoch is sorted by system prompt, then length,
    so a batch mostly shares one system prompt, which the shared-prefix forward runs once for the batch.
    """
    g = torch.Generator().manual_seed(seed + 1000 * stage + epoch)
    order = torch.randperm(len(lengths), generator=g).tolist()
    order += order[:-len(order) % world]
    if group_by_length:
        window = len(order) if prompts is not None else 16 * batch_size
        key = (lambda i: (prompts[i], -lengths[i])) if prompts is not None else (lambda i: -lengths[i])
        order = [i for w in range(0, len(order), window) for i in sorted(order[w:w + window], key=key)]
    batches = [order[i:i + batch_size] for i in range(0, len(order), batch_size)]
    if group_by_length:
        batches = [batches[i] for i in torch.randperm(len(batches), generator=g).tolist()]
    return batches


def stage_batches(lengths: Sequence[int], stage: int, first_step: int, n_steps: int, epoch_steps: int,
                  cfg: EPLConfig, world: int, prompts: Sequence[int] | None = None) -> Iterator[tuple[int, list[int]]]:
    """(epoch, global batch) of each step of a stage from first_step on, epoch after epoch; an epoch's order
    is drawn once, when the stage enters it (a resumed stage enters mid-epoch)."""
    epoch, batches = -1, []
    for step in range(first_step, n_steps):
        if step // epoch_steps != epoch:
            epoch = step // epoch_steps
            batches = epoch_batches(lengths, stage, epoch, cfg.batch_size, world, cfg.seed, cfg.group_by_length,
                                    prompts)
        yield epoch, batches[step % epoch_steps]


def rank_micro_batches(batch: Sequence[int], rank: int, world: int, micro: int) -> list[list[int]]:
    """This process's share of a global batch, cut into micro-batches: every world-th sample, so that with
    length grouping all processes get similar lengths (and wait little for each other at the all-reduce)."""
    share = list(batch[rank::world])
    return [share[i:i + micro] for i in range(0, len(share), micro)]


def prompt_ids(samples: Sequence[Sample]) -> list[int]:
    """One id per distinct system prompt, numbered in order of first appearance (a stable sort key)."""
    ids: dict[str, int] = {}
    return [ids.setdefault(s.system, len(ids)) for s in samples]


def sample_length(sample: Sample) -> int:
    """Cheap proxy of the token length for grouping (characters; the image adds the same to every sample)."""
    return len(sample.system) + len(sample.user) + len(sample.response)


def plan_steps(stages: Sequence[Stage], epoch_steps: Sequence[int], max_steps: int) -> list[int]:
    """Optimizer steps of each stage: its epochs' worth, or a share of max_steps in the same proportions."""
    full = [s.epochs * e for s, e in zip(stages, epoch_steps)]
    if not max_steps:
        return full
    total = sum(full)
    bounds = [round(max_steps * sum(full[:i + 1]) / total) for i in range(len(full))]
    return [b - a for a, b in zip([0] + bounds[:-1], bounds)]


# ----------------------------------------------------------------------------------------------------
# Output: loss.csv, loss.png, checkpoints (trainer.run.folder).

def plot_loss(folder: RunFolder, rows: Sequence[dict]) -> None:
    """loss.png: loss against step, one colour per curriculum stage, so a stage's effect shows at a glance."""
    folder.plot("loss.png", rows, x=lambda r: r["step"], xlabel="optimizer step",
                panels=[("loss", "NLL per response token")], title=f"EPL training loss (final {rows[-1]['loss']:.3f})",
                group=lambda r: f"stage {r['stage']}: {r['priors']}")


def save_checkpoint(folder: RunFolder, policy: HFPolicy, procs: Processes, cfg: EPLConfig, history: list[dict],
                    optimizer: torch.optim.Optimizer, scheduler: LambdaLR, *, global_step: int, stage: int,
                    stage_step: int, stage_steps: list[int]) -> None:
    """Everything an exact resume needs: the weights, this stage's optimizer and schedule, every process's
    RNG state and the position in the step plan (the data order follows from it). loss.csv is rewritten
    with it: a run resumed from here starts its loss.csv from the checkpoint's history."""
    rngs = procs.gather(rng_state())
    # Collectives under FSDP, so every rank takes part; under DDP only rank 0 needs the optimizer's copy.
    weights = full_weights(policy.model)
    optimizer_saved = optimizer_state(policy.model, optimizer) if procs.main or is_sharded(policy.model) else None
    if not procs.main:
        return
    with folder.checkpoint(f"checkpoint-{global_step}") as tmp:
        save_policy(policy, tmp, weights)
        torch.save({"global_step": global_step, "stage": stage, "stage_step": stage_step, "stage_steps": stage_steps,
                    "world_size": procs.world, "optimizer": optimizer_saved, "scheduler": scheduler.state_dict(),
                    "rng": rngs, "history": history, "config": asdict(cfg)}, tmp / STATE_FILE)
    folder.keep_newest(cfg.keep_checkpoints)
    folder.write_csv("loss.csv", history, CSV_FIELDS)


# ----------------------------------------------------------------------------------------------------
# Set-up: processes, data, resume point, model, optimizer.

def stage_datasets(cfg: EPLConfig, stages: Sequence[Stage], data: Mapping[str, Sequence[Sample]],
                   world: int) -> list[list[Sample]]:
    """The samples of each stage, after checking the settings: a mistake should stop the run here, not
    after the model is loaded or a stage has been trained."""
    datasets = []
    for stage in stages:
        missing = [p for p in stage.priors if not data.get(p)]
        if missing:
            raise InputError(f"curriculum {cfg.curriculum!r} needs prior(s) {missing}; the data has "
                             f"{ {k: len(v) for k, v in data.items()} }")
        datasets.append([s for p in stage.priors for s in data[p]])
    if cfg.batch_size % (cfg.micro_batch_size * world):
        raise InputError(f"batch_size {cfg.batch_size} is not a multiple of micro_batch_size "
                         f"{cfg.micro_batch_size} x {world} process(es)")
    if cfg.loss_reduction not in ("token", "sample"):
        raise InputError(f"loss_reduction must be token or sample, not {cfg.loss_reduction!r}")
    if cfg.action_weight <= 0:
        raise InputError(f"action_weight must be above 0, not {cfg.action_weight}")
    if cfg.bf16 not in ("auto", "on", "off"):
        raise InputError(f"bf16 must be auto, on or off, not {cfg.bf16!r}")
    parse_loggers(cfg.logger)
    if cfg.lora_rank < 0:
        raise InputError(f"lora_rank must be 0 (full fine-tuning) or more, not {cfg.lora_rank}")
    if cfg.strategy not in ("auto", *STRATEGIES):
        raise InputError(f"strategy must be auto, {' or '.join(STRATEGIES)}, not {cfg.strategy!r}")
    if cfg.strategy == "fsdp" and cfg.lora_rank:
        raise InputError("--strategy fsdp with --lora-rank is not supported: LoRA's point is a model that fits "
                         "one GPU, so use ddp")
    return datasets


def choose_strategy(cfg: EPLConfig, procs: Processes, seq_length: int) -> str:
    """cfg.strategy, with auto resolved: FSDP on GPUs where `era plan` says DDP does not fit, else DDP."""
    if cfg.strategy != "auto":
        return cfg.strategy
    if procs.world == 1 or not procs.use_cuda or cfg.lora_rank:
        return "ddp"
    from trainer.run.memory_plan import PlanConfig, plan

    memory = torch.cuda.get_device_properties(procs.device).total_memory / 2 ** 30
    need = plan(PlanConfig(model=cfg.model, gpus=procs.world, gpu_memory_gib=memory, seq_length=seq_length,
                           micro_batch_size=cfg.micro_batch_size, gradient_checkpointing=cfg.gradient_checkpointing,
                           freeze_vision=cfg.freeze_vision, reference=False))
    return "ddp" if need["epl"]["ddp"]["fits"] else "fsdp"


def load_resume_state(cfg: EPLConfig, world: int, stage_steps: list[int]) -> tuple[Path | None, dict | None]:
    """The checkpoint folder to continue from and its trainer state (None, None for a fresh run). The data
    order and the schedules follow from the process count and the step plan, so both must match."""
    if not cfg.resume:
        return None, None
    found = RunFolder(cfg.out).numbered_checkpoints() if cfg.resume == "latest" else [Path(cfg.resume)]
    if not found:
        raise InputError(f"--resume latest: no checkpoint-N/ with {STATE_FILE} in {cfg.out}")
    resume_dir = found[-1]
    state = torch.load(resume_dir / STATE_FILE, map_location="cpu", weights_only=True)
    if state["world_size"] != world or state["stage_steps"] != stage_steps:
        raise InputError(f"{resume_dir} was written by a run with {state['world_size']} process(es) and stage "
                         f"steps {state['stage_steps']}; this run has {world} and {stage_steps}")
    return resume_dir, state


def seed_rngs(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def setup_model(cfg: EPLConfig, resume_dir: Path | None, procs: Processes, datasets: Sequence[Sequence[Sample]],
                strategy: str = "ddp", bf16: bool = False) -> tuple[HFPolicy, torch.nn.Module, list[torch.nn.Parameter]]:
    """The policy in training mode (from the checkpoint when resuming), its trainable parameters and the
    module to run the forward through: the shared-prefix forward, under torchrun in DDP or over a model
    sharded by FSDP (trainer/run/sharding.py). A LoRA run resumes from the base model with its adapters
    loaded back (trainer/run/lora.py)."""
    from_checkpoint = resume_dir is not None and not cfg.lora_rank
    # Trained weights stay float32 under bf16 autocast: AdamW steps of a 1e-5 rate vanish in bf16 weights (8
    # mantissa bits). A LoRA base is frozen and keeps the checkpoint's dtype; its adapters are float32.
    policy = HFPolicy(HFPolicyConfig(model=str(resume_dir) if from_checkpoint else cfg.model, device=procs.device,
                                     dtype="auto" if cfg.lora_rank else "float32"))
    model = policy.model
    if cfg.freeze_vision:
        policy.freeze_vision(train_merger=cfg.train_merger)
    if cfg.lora_rank:
        add_adapters(policy, cfg.lora_rank)
        if resume_dir is not None:
            load_trainable(policy, resume_dir)
    if cfg.gradient_checkpointing:
        model.activation_checkpointing_enable(activation_checkpointing_kwargs={"use_reentrant": False})
    model.train()
    if procs.world > 1 and strategy == "fsdp":
        shard(model, bf16)   # in place: the parameters become this process's shards
    params = [p for p in model.parameters() if p.requires_grad]
    forward = SharedPrefixLM(model, policy.family, policy.suppressed,
                             enabled=cfg.shared_prefix and not cfg.gradient_checkpointing)
    if procs.world > 1 and strategy == "ddp":
        # A text-only batch leaves a trainable vision tower without gradients on that rank.
        has_text_only = any(s.image is None for d in datasets for s in d)
        vision_trains = any(p.requires_grad for p in policy.vision_parameters())
        forward = DistributedDataParallel(forward, find_unused_parameters=has_text_only and vision_trains)
    return policy, forward, params


def stage_optimizer(cfg: EPLConfig, params: Sequence[torch.nn.Parameter],
                    n_steps: int) -> tuple[torch.optim.AdamW, LambdaLR]:
    """A fresh AdamW and cosine schedule with warm-up for one stage, as a fine-tuning run of its own would
    start; biases, norms and other 1-D parameters never decay."""
    optimizer = torch.optim.AdamW([{"params": [p for p in params if p.ndim >= 2], "weight_decay": cfg.weight_decay},
                                   {"params": [p for p in params if p.ndim < 2], "weight_decay": 0.0}], lr=cfg.lr)
    scheduler = get_cosine_schedule_with_warmup(optimizer, math.ceil(cfg.warmup_ratio * n_steps), n_steps)
    return optimizer, scheduler


def resume_stage(state: dict, model: torch.nn.Module, optimizer: torch.optim.Optimizer, scheduler: LambdaLR,
                 rank: int) -> int:
    """Put the interrupted stage back where the checkpoint left it (written under either strategy);
    returns its step count so far."""
    load_optimizer_state(model, optimizer, state["optimizer"])
    scheduler.load_state_dict(state["scheduler"])
    set_rng_state(state["rng"][rank])
    return state["stage_step"]


def plan_summary(cfg: EPLConfig, stages: Sequence[Stage], datasets: Sequence[Sequence[Sample]],
                 stage_steps: Sequence[int], world: int, n_params: int, bf16: bool) -> str:
    accum = cfg.batch_size // (cfg.micro_batch_size * world)
    return (f"EPL {cfg.curriculum}: " + ", ".join(
        f"stage {i + 1} {'+'.join(s.priors)} ({len(d)} samples, {s.epochs} epoch(s), {n} steps)"
        for i, (s, d, n) in enumerate(zip(stages, datasets, stage_steps)))
        + f"; batch {cfg.batch_size} = {cfg.micro_batch_size} x {world} process(es) x {accum} accumulation;"
        f" {n_params:,} trainable parameters; bf16 {'on' if bf16 else 'off'}")


# ----------------------------------------------------------------------------------------------------
# One optimizer step.

def action_weights(labels: torch.Tensor, action_ids: tuple[int, int], weight: float) -> torch.Tensor:
    """Per-position loss weights for ``labels``: ``weight`` from the token after each <|action_start|> up to
    and including its <|action_end|>, 1 elsewhere (the mask of ignored positions is the caller's)."""
    start, end = action_ids
    opened = torch.cumsum(labels == start, dim=-1)
    closed = torch.cumsum(labels == end, dim=-1) - (labels == end).long()   # an end token is still inside
    inside = (opened > closed) & (labels != start)
    return torch.where(inside, weight, 1.0)


def train_step(forward: torch.nn.Module, micro_batches: Sequence[dict[str, torch.Tensor]],
               params: Sequence[torch.nn.Parameter], optimizer: torch.optim.Optimizer, scheduler: LambdaLR,
               cfg: EPLConfig, procs: Processes, bf16: bool,
               action_ids: tuple[int, int]) -> tuple[float, float, float, float, float]:
    """Forward and backward over this process's micro-batches of one global batch, then clip and step.

    The loss is divided by the response tokens (or samples) of the whole global batch, counted before any
    forward, so that gradient accumulation and DDP give exactly the gradient of the one big batch. DDP
    synchronises the gradients on the last micro-batch only. Returns this process's summed NLL, the global
    batch's tokens and samples, the gradient norm before clipping and the learning rate the step used.
    ``action_ids`` are the token ids of <|action_start|> and <|action_end|>, for ``cfg.action_weight``; the
    NLL returned is the plain, unweighted one, so loss curves stay comparable across weights."""
    n_tokens = sum(int((b["labels"][:, 1:] != IGNORE_INDEX).sum()) for b in micro_batches)
    n_samples = sum(b["labels"].shape[0] for b in micro_batches)
    global_tokens, global_samples = procs.all_sum(n_tokens, n_samples)
    denominator = global_tokens if cfg.loss_reduction == "token" else global_samples
    nll_sum = 0.0
    for i, micro_batch in enumerate(micro_batches):
        inputs = {k: v.to(procs.device) for k, v in micro_batch.items()}
        labels = inputs.pop("labels")
        sync = nullcontext() if procs.world == 1 or i == len(micro_batches) - 1 else no_gradient_sync(forward)
        # Logits only from the position before the batch's first response token on: the prompt's would be
        # a (rows x prompt x vocabulary) tensor that no loss reads (3 GB at the high level, batch 8).
        labelled = (labels != IGNORE_INDEX).any(0).nonzero()
        keep = labels.shape[1] - int(labelled[0]) + 1 if len(labelled) else 1
        with sync, torch.autocast(procs.device.split(":")[0], dtype=torch.bfloat16, enabled=bf16):
            logits, offset = forward(**inputs, logits_to_keep=keep)
            targets = labels[:, offset + 1:]
            token_nll = F.cross_entropy(logits[:, :-1].flatten(0, 1).float(), targets.flatten(),
                                        ignore_index=IGNORE_INDEX, reduction="none")
            weighted = token_nll if cfg.action_weight == 1.0 else token_nll * action_weights(
                targets, action_ids, cfg.action_weight).flatten()
            # DDP averages gradients over ranks: scale by world to get the global sum / denominator.
            (weighted.sum() * procs.world / denominator).backward()
        nll_sum += token_nll.sum().item()
    grad_norm = norm_value(torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm or math.inf))
    lr = scheduler.get_last_lr()[0]
    optimizer.step()
    scheduler.step()
    optimizer.zero_grad(set_to_none=True)
    return nll_sum, global_tokens, global_samples, grad_norm, lr


# ----------------------------------------------------------------------------------------------------

def train(cfg: EPLConfig, data: Mapping[str, Sequence[Sample]]) -> EPLResult:
    """Run the curriculum of `cfg` on `data` ({prior name: samples}), resuming if asked; only rank 0 writes."""
    procs = init_processes(cfg.device, cfg.num_threads)
    folder = RunFolder(cfg.out)
    stages = resolve_curriculum(cfg.curriculum, cfg.epochs)
    datasets = stage_datasets(cfg, stages, data, procs.world)
    lengths = [[sample_length(s) for s in d] for d in datasets]
    prompts = [prompt_ids(d) for d in datasets] if cfg.group_by_prompt else [None] * len(datasets)
    epoch_steps = [math.ceil(math.ceil(len(d) / procs.world) * procs.world / cfg.batch_size) for d in datasets]
    stage_steps = plan_steps(stages, epoch_steps, cfg.max_steps)
    resume_dir, state = load_resume_state(cfg, procs.world, stage_steps)
    seed_rngs(cfg.seed + procs.rank)
    bf16 = cfg.bf16 == "on" or (cfg.bf16 == "auto" and native_bf16(procs.device))
    strategy = choose_strategy(cfg, procs, max(max(n) for n in lengths))
    policy, forward, params = setup_model(cfg, resume_dir if state else None, procs, datasets, strategy, bf16)
    pad_id = policy.tokenizer.pad_token_id
    action_ids = tuple(policy.tokenizer.convert_tokens_to_ids(t) for t in (ACTION_START, ACTION_END))
    if cfg.action_weight != 1.0 and any(i is None or i == policy.tokenizer.unk_token_id for i in action_ids):
        raise InputError(f"--action-weight needs the ERA tags as single tokens; {cfg.model} writes them as text "
                         "(era_tags: text in its config)")
    history: list[dict] = state["history"] if state else []
    global_step = state["global_step"] if state else 0
    if procs.main:
        folder.create().write_csv("loss.csv", history, CSV_FIELDS)   # the header, and a resumed run's rows so far
        print(plan_summary(cfg, stages, datasets, stage_steps, procs.world, sum(p.numel() for p in params), bf16),
              flush=True)
    events = TensorBoardLog(folder.path, cfg.logger if procs.main else "csv")
    bar = tqdm(total=sum(stage_steps), initial=global_step, disable=not (procs.main and cfg.progress),
               desc="EPL", unit="step", dynamic_ncols=True)

    # The curriculum: stage after stage, each a fine-tuning run of its own with a fresh AdamW and schedule.
    start = time.perf_counter()
    samples_seen = 0
    stopped_early = False
    first_stage = state["stage"] if state else 0
    for stage_index in range(first_stage, len(stages)):
        stage, dataset, n_steps = stages[stage_index], datasets[stage_index], stage_steps[stage_index]
        optimizer, scheduler = stage_optimizer(cfg, params, n_steps)
        resuming = state is not None and stage_index == first_stage
        stage_step = resume_stage(state, policy.model, optimizer, scheduler, procs.rank) if resuming else 0
        for epoch, batch in stage_batches(lengths[stage_index], stage_index, stage_step, n_steps,
                                          epoch_steps[stage_index], cfg, procs.world, prompts[stage_index]):
            micro_batches = [collate([encode_sample(policy, dataset[i], cfg.max_seq_length) for i in indices], pad_id)
                             for indices in rank_micro_batches(batch, procs.rank, procs.world, cfg.micro_batch_size)]
            nll_sum, tokens, samples, grad_norm, lr = train_step(forward, micro_batches, params, optimizer, scheduler,
                                                                  cfg, procs, bf16, action_ids)
            stage_step += 1
            global_step += 1
            samples_seen += int(samples)

            # Every rank takes part in this reduction, which also carries the stop decision.
            over_budget = cfg.time_budget_s > 0 and time.perf_counter() - start >= cfg.time_budget_s
            global_nll, stop_votes = procs.all_sum(nll_sum, float(over_budget))
            loss = global_nll / tokens
            if procs.main and (global_step % cfg.log_interval == 0 or stage_step == n_steps):
                history.append({"step": global_step, "stage": stage_index + 1, "priors": "+".join(stage.priors),
                                "epoch": epoch + 1, "loss": round(loss, 6), "lr": lr, "grad_norm": round(grad_norm, 6),
                                "samples": int(samples), "tokens": int(tokens),
                                "elapsed_s": round(time.perf_counter() - start, 3)})
                folder.write_csv("loss.csv", history[-1:], CSV_FIELDS, append=True)   # followed as it goes, bar or no bar
                events.write(history[-1], global_step)
            bar.update(1)
            bar.set_postfix(stage=stage_index + 1, epoch=epoch + 1, loss=f"{loss:.4f}", lr=f"{lr:.2e}", refresh=False)

            stopped_early = stop_votes > 0
            last_step = stage_index == len(stages) - 1 and stage_step == n_steps
            if (cfg.save_interval and global_step % cfg.save_interval == 0) or stopped_early or last_step:
                save_checkpoint(folder, policy, procs, cfg, history, optimizer, scheduler, global_step=global_step,
                                stage=stage_index, stage_step=stage_step, stage_steps=stage_steps)
            if stopped_early:
                break
        if stopped_early:
            break
    seconds = time.perf_counter() - start
    bar.close()
    events.close()

    weights = full_weights(policy.model)   # a collective under FSDP
    if procs.main:
        save_policy(policy, folder.path, weights)
        if history:
            folder.write_csv("loss.csv", history, CSV_FIELDS)
            plot_loss(folder, history)
    procs.finish()
    return EPLResult(steps=global_step, samples=samples_seen, seconds=seconds,
                     first_loss=history[0]["loss"] if history else math.nan,
                     final_loss=history[-1]["loss"] if history else math.nan,
                     world_size=procs.world, out=str(folder.path), stopped_early=stopped_early,
                     strategy=strategy if procs.world > 1 else "ddp", param_bytes=local_bytes(policy.model))
