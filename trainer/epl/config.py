"""The settings of an EPL run (`era train epl`'s flags, the keys of its `--config` file). Kept apart from the
loop so that reading them (every `era` command builds its parser from them) does not import torch."""
from __future__ import annotations

from dataclasses import dataclass, field

from trainer.epl.curriculum import CURRICULA
from trainer.run.tensorboard_log import logger_field


@dataclass
class EPLConfig:
    model: str = field(default="", metadata={
        "help": "policy folder to fine-tune (save_pretrained layout: `era model init` or a Qwen2.5-VL checkpoint)"})
    out: str = field(default="", metadata={
        "help": "output folder: the final model (loadable by the agent node), checkpoint-N/ folders, "
                "loss.csv and loss.png"})
    curriculum: str = field(default="env_anc+traj_aug", metadata={
        "help": f"EPL configuration of the paper's ablation table: {', '.join(CURRICULA)} (default: ERA's, "
                "the environment-anchored priors, then the trajectory-augmented ones: the paper's best)"})
    epochs: tuple[int, ...] = field(default=(), metadata={
        "help": "epochs of each stage, overriding the curriculum's (paper: 1 for a prior stage, 2 for "
                "trajectories), e.g. 1,2"})
    lr: float = field(default=1e-3, metadata={
        "help": "peak learning rate (paper: 1e-5 for the pretrained 3B model; a randomly initialised tiny "
                "model learns from scratch and needs a far higher one, see docs/results.md, \"EPL's learning rate\")"})
    batch_size: int = field(default=16, metadata={
        "help": "global batch in samples per optimizer step, over all processes (paper: 16)"})
    micro_batch_size: int = field(default=8, metadata={
        "help": "samples per forward pass and process; gradient accumulation = batch_size / (micro_batch_size "
                "x processes), which must be a whole number"})
    warmup_ratio: float = field(default=0.05, metadata={
        "help": "fraction of each stage's steps with linear warm-up before the cosine decay (paper: 0.05)"})
    weight_decay: float = field(default=0.0, metadata={
        "help": "AdamW decoupled weight decay on weight matrices (biases, norms and 1-D parameters never decay)"})
    max_grad_norm: float = field(default=1.0, metadata={
        "help": "clip the global gradient norm to this (0: no clipping, the norm is still logged)"})
    group_by_prompt: bool = field(default=False, metadata={
        "help": "with group_by_length, sort each epoch by system prompt first, so a batch mostly shares one: the "
                "shared-prefix forward then runs it once per batch (the high level's system prompt holds the "
                "episode's skill list, most of a sample); ours, not the paper's"})
    group_by_length: bool = field(default=True, metadata={
        "help": "batch samples of similar length together (less padding, faster on a CPU); off: plain shuffle"})
    loss_reduction: str = field(default="token", metadata={
        "help": "token: mean NLL over the global batch's response tokens (the HF Trainer recipe the paper built "
                "on); sample: sum over each response, mean over samples (the paper's formula written out)"})
    action_weight: float = field(default=1.0, metadata={
        "help": "weight of the action's tokens (after <|action_start|>, through <|action_end|>) in the loss; 1 is "
                "the paper's plain NLL. The action is a few tokens after a thought of a hundred or more, so a "
                "model can fit the thought and still guess the skill id or the coordinates (ours, not the paper's)"})
    freeze_vision: bool = field(default=True, metadata={"help": "freeze the ViT, as the paper does"})
    train_merger: bool = field(default=True, metadata={
        "help": "with freeze_vision, keep training the patch merger (the vision-to-text projector)"})
    strategy: str = field(default="auto", metadata={
        "help": "how torchrun's processes hold the model: ddp (a whole copy each), fsdp (FSDP2 shards: 1/N of the "
                "weights, gradients and AdamW state each), auto (fsdp on GPUs where `era plan` says ddp does not "
                "fit, else ddp)"})
    lora_rank: int = field(default=0, metadata={
        "help": "train LoRA adapters of this rank on the language model's projections instead of all its weights "
                "(0: full fine-tuning); the saved folders are plain, the adapters merged in (docs/scale.md)"})
    shared_prefix: bool = field(default=True, metadata={
        "help": "run the system prompt, common to every sample of a batch, once per micro-batch instead of once "
                "per sample (same loss and gradients, much less compute at the low level, where the prompt is "
                "most of a sample); off under gradient checkpointing"})
    gradient_checkpointing: bool = field(default=False, metadata={
        "help": "recompute activations in the backward pass: less memory, more time (the forward runs twice)"})
    bf16: str = field(default="auto", metadata={
        "help": "bfloat16 autocast: auto (on where the hardware computes in bf16: a CUDA GPU that supports it, or a "
                "CPU with AVX512_BF16 or AMX; off elsewhere, where it is emulated and many times slower), on, off"})
    max_seq_length: int = field(default=8192, metadata={
        "help": "longest prompt + response in tokens (paper: 8192); longer responses are cut, a longer "
                "prompt is an error"})
    seed: int = field(default=0, metadata={"help": "seed of the data order and of every RNG"})
    device: str = field(default="auto", metadata={
        "help": "cpu, cuda (auto: cuda if available; under torchrun each process takes cuda:LOCAL_RANK)"})
    num_threads: int = field(default=0, metadata={
        "help": "torch CPU threads per process (0: the usable cores divided by the processes on this node)"})
    logger: str = logger_field()
    log_interval: int = field(default=1, metadata={"help": "write a loss.csv row every this many steps"})
    save_interval: int = field(default=200, metadata={
        "help": "write a resumable checkpoint every this many steps (0: only at the end)"})
    keep_checkpoints: int = field(default=2, metadata={"help": "keep only the newest this many checkpoint-N/"})
    max_steps: int = field(default=0, metadata={
        "help": "run the whole curriculum in exactly this many optimizer steps, shared between the stages in "
                "proportion to their epochs x data, cycling or cutting epochs (0: the curriculum's epochs)"})
    time_budget_s: float = field(default=0.0, metadata={
        "help": "stop after this many seconds of this invocation, saving a checkpoint and the model (0: none); "
                "the schedule is not shortened"})
    resume: str = field(default="", metadata={
        "help": "checkpoint folder to continue from, or 'latest' for the newest checkpoint-N/ in out"})
    progress: bool = field(default=True, metadata={"help": "show a tqdm progress bar (rank 0)"})
