"""The settings of a PPO run (`era train ppo`'s flags, the keys of its `--config` file) and the presets of
model families. Kept apart from the loop so that reading them (every `era` command builds its parser from
them) does not import torch."""
from __future__ import annotations

from dataclasses import dataclass, field

from trainer.rl.advantages import ESTIMATORS, TURN
from trainer.run.tensorboard_log import logger_field

REWARDS = {"outcome": (False, False), "subgoal": (True, False), "behavior": (False, True), "all": (True, True)}


@dataclass
class PPOConfig:
    model: str = field(default="", metadata={"help": "EPL checkpoint folder; actor and critic both start from it"})
    out: str = field(default="", metadata={"help": "run folder: checkpoints, metrics.csv, plots, rollout bags"})
    suite: str = field(default="low", metadata={"help": "task level: low (EB-Manipulation) or high (EB-ALFRED)"})
    subsets: tuple[str, ...] = field(default=("base",), metadata={"help": "subsets the training episodes come from"})
    envs: int = field(default=2, metadata={"help": "environment namespaces (sim + reward node each), per process"})
    episodes_per_iteration: int = field(default=0, metadata={
        "help": "rollout batch in episodes, all processes together; 0 = one per environment (the paper: "
                "rollout batch = environments)"})
    iterations: int = field(default=50, metadata={"help": "PPO iterations (the paper: 15 high level, 50 low level)"})
    first_index: int = field(default=0, metadata={"help": "index of the first training episode of each subset"})
    train_episodes: int = field(default=0, metadata={
        "help": "size of the training set: the iterations cycle through episodes first_index .. first_index+N-1 "
                "(0: fresh episodes every iteration)"})
    image_size: int = field(default=112, metadata={"help": "camera image side (match the model's training)"})
    gamma: float = field(default=0.99, metadata={"help": "discount gamma (between turns)"})
    lam: float = field(default=0.99, metadata={"help": "GAE lambda (between turns)"})
    token_gamma: float = field(default=1.0, metadata={
        "help": "discount between two tokens of one response, for the token- and bi-level estimators (1, as "
                "verl's token-level PPO and VAGEN's bi-level GAE)"})
    token_lam: float = field(default=1.0, metadata={
        "help": "GAE lambda between two tokens of one response, for the token- and bi-level estimators"})
    gae: str = field(default=TURN, metadata={"help": f"advantage estimator: {', '.join(ESTIMATORS)} (ablation)"})
    norm_adv: bool = field(default=False, metadata={
        "help": "whiten the actor's advantages over the iteration's response tokens (all processes), as verl "
                "and CleanRL do; off = the paper's equations. The value targets keep the raw advantages"})
    bootstrap_truncated: bool = field(default=False, metadata={
        "help": "bootstrap an episode cut off at the step limit from V(x_{T+1}); off = the paper's V = 0"})
    clip: float = field(default=0.2, metadata={"help": "PPO ratio clip epsilon"})
    value_clip: float = field(default=0.5, metadata={"help": "value-loss clip range around V_old"})
    update_epochs: int = field(default=1, metadata={"help": "passes over each rollout batch"})
    minibatch_turns: int = field(default=16, metadata={"help": "turn-level experiences per PPO mini-batch"})
    token_mean: bool = field(default=False, metadata={
        "help": "average the policy loss over all tokens of the mini-batch instead of per response, then per turn"})
    entropy_coef: float = field(default=0.001, metadata={"help": "entropy bonus of the actor loss"})
    kl_coef: float = field(default=0.0, metadata={"help": "KL penalty to the EPL reference policy (0 = off, the paper)"})
    target_kl: float = field(default=0.0, metadata={
        "help": "skip the actor's remaining mini-batches of an iteration once one measures an approximate KL to "
                "the rollout policy above this (0 = off, the paper); the critic goes on"})
    max_grad_norm: float = field(default=1.0, metadata={"help": "gradient-norm clip, actor and critic"})
    actor_lr: float = field(default=6e-7, metadata={"help": "actor AdamW learning rate (paper: 6e-7 low, 1e-6 high)"})
    critic_lr: float = field(default=1e-5, metadata={"help": "critic AdamW learning rate (paper: 1e-5)"})
    dtype: str = field(default="auto", metadata={
        "help": "weight dtype of actor, critic and reference: float32, bfloat16, float16 or auto (the checkpoint's "
                "own on a GPU, float32 on a CPU); the critic's value head stays float32"})
    bf16: str = field(default="auto", metadata={
        "help": "bfloat16 autocast of the update phase: auto (where the hardware computes in bf16: a CUDA GPU that "
                "supports it, or a CPU with AVX512_BF16 or AMX), on, off"})
    lora_rank: int = field(default=0, metadata={
        "help": "train LoRA adapters of this rank on the actor's and the critic's language-model projections (the "
                "critic's value head in full) instead of all their weights (0: full fine-tuning); saved folders "
                "are plain, the adapters merged in (docs/scale.md)"})
    freeze_vision: bool = field(default=False, metadata={
        "help": "freeze the vision towers (paper: frozen at the high level, trained at the low level)"})
    critic_warmup: int = field(default=3, metadata={
        "help": "critic-only passes over the initial rollout; the actor first moves on the next one (paper: 3)"})
    critic_fit: float = field(default=0.0, metadata={
        "help": "before the warm-up, set the value head to a ridge least-squares fit of the initial rollout's "
                "value targets, with this penalty on standardised states (0 = off, the paper)"})
    drop_settled: bool = field(default=False, metadata={
        "help": "update only on the episodes of layouts whose rollout episodes earned different task returns "
                "(success + subgoal terms), as DAPO's dynamic sampling does. Needs a training set played several "
                "times a rollout (off = the paper; at the high level it made the policy fall: docs/lab/ppo-learning.md, "
                "\"Only the layouts that vary\")"})
    temperature: float = field(default=1.0, metadata={"help": "rollout sampling temperature (evaluation is greedy)"})
    top_p: float = field(default=1.0, metadata={"help": "rollout nucleus mass"})
    max_new_tokens: int = field(default=512, metadata={"help": "response length limit per turn"})
    reward: str = field(default="all", metadata={
        "help": f"reward components (ablation): {', '.join(REWARDS)} (outcome = success only)"})
    seed: int = field(default=0, metadata={"help": "seed of sampling, mini-batch order and episode order"})
    turn_timeout_s: float = field(default=120.0, metadata={"help": "seconds a turn may take before the episode fails"})
    logger: str = logger_field()
    save_interval: int = field(default=1, metadata={"help": "save a checkpoint every N iterations (0: only at the end)"})
    resume: bool = field(default=False, metadata={
        "help": "continue from OUT/checkpoint (actor, critic, optimizers, RNG, iteration) instead of starting anew"})
    record: bool = field(default=True, metadata={
        "help": "record every namespace's rollouts to a bag under OUT/rollouts (replayable, EPL-ready)"})
    progress: bool = field(default=True, metadata={"help": "show a tqdm progress bar of the rollout episodes"})


PRESETS = {
    # The paper's learning rates suit a pretrained 3B model; the randomly initialised tiny model needs
    # far larger steps to move at all within a CPU budget.
    "qwen-low": {"actor_lr": 6e-7, "critic_lr": 1e-5, "freeze_vision": False, "iterations": 50},
    "qwen-high": {"actor_lr": 1e-6, "critic_lr": 1e-5, "freeze_vision": True, "iterations": 15},
    "embedded": {"actor_lr": 1e-4, "critic_lr": 1e-3, "freeze_vision": False},
}
