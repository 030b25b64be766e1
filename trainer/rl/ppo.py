"""ERA's second stage: turn-level PPO that drives episodes over the ROS graph (seed, "Turn-level Policy
Optimization" and appendix "Reinforcement Learning").

One iteration: roll out a batch of episodes in the environment namespaces (trainer.rl.rollout), score every
turn's state with the critic, compute advantages (turn-level GAE by default, trainer.rl.advantages), then
one epoch of PPO over shuffled mini-batches of turns: the clipped policy loss with an entropy bonus for
the actor, the clipped value loss for the critic, separate AdamW optimizers and learning rates, gradient
clipping. Before the first update the critic is warmed up on the initial rollout with the actor fixed.
After every update the trainer publishes `training_step`, so the reward node's shaping limit applies.

Both actor and critic start from the EPL checkpoint. The defaults are the paper's for a real
Qwen2.5-VL; `PRESETS["embedded"]` holds the learning rates for the tiny default model.

Under torchrun (`torchrun --nproc_per_node 2 --no-python era train ppo ...`) every process plays its own
`envs` namespaces and its share of the iteration's episodes, and the update is data-parallel: each
process weighs its share of a mini-batch by its size, the gradients are summed over the processes, so
every process takes the step of the whole mini-batch and the copies stay identical.
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from agent_node.hf_backend import HFPolicy, HFPolicyConfig, check_checkpoint
from agent_node.policy import SamplingOptions
from era_ros.bags.recording import recording, wait_for_recorder
from era_ros.contract.subsets import check_episodes
from era_ros.errors import InputError
from era_ros.graph.node_list import environment_nodes
from trainer.rl.advantages import (ESTIMATORS, TOKEN, TURN, bi_level_gae, final_value, token_level_gae,
                                   turn_advantages_per_token, turn_level_gae)
from trainer.rl.config import REWARDS, PPOConfig
from trainer.rl.critic import Critic
from trainer.run.folder import STATE_FILE, RunFolder
from trainer.run.lora import add_adapters, load_trainable, save_policy
from trainer.run.tensorboard_log import TensorBoardLog, parse_loggers
from trainer.run.processes import Processes, init_processes, native_bf16
from trainer.rl.ppo_loss import entropy, kl_to_reference, policy_loss, value_loss
from trainer.rl.rollout import EpisodeRecord, EpisodeSpec, collect, environments

@dataclass
class Experience:
    """One turn ready for the update: what the rollout recorded plus the critic's view of it."""

    prompt: object
    token_ids: list[int]
    old_logprobs: torch.Tensor
    advantages: torch.Tensor       # per response token (A_t repeated for turn-level GAE)
    old_values: torch.Tensor       # V(x_t) (turn-level) or the value before each token
    returns: torch.Tensor          # regression targets: advantages + old values


def graph_nodes(cfg: PPOConfig) -> list[dict]:
    """A namespace of PPO: the simulator and the reward node with the reward terms PPO learns from; the
    trainer itself is the actor."""
    use_subgoal, use_behavior = REWARDS[cfg.reward]
    return environment_nodes(cfg.suite, cfg.image_size, "caller",
                             reward_params={"use_subgoal": use_subgoal, "use_behavior": use_behavior})


def episode_specs(cfg: PPOConfig, iteration: int, procs: Processes) -> list[EpisodeSpec]:
    """Iteration k takes the k-th block of training episodes, subsets in turn, wrapping around a training
    set of ``train_episodes`` if one is set; each process takes every world-th episode of the block."""
    n = cfg.episodes_per_iteration or cfg.envs * procs.world
    specs = []
    for k in range(iteration * n, iteration * n + n):
        index = cfg.first_index + (k % cfg.train_episodes if cfg.train_episodes else k)
        specs.append(EpisodeSpec(cfg.subsets[(cfg.first_index + k) % len(cfg.subsets)], index, "train", 0))
    return specs[procs.rank::procs.world]


@torch.no_grad()
def experiences(episodes: Sequence[EpisodeRecord], critic: Critic, cfg: PPOConfig) -> list[Experience]:
    """Values from the critic, advantages from the chosen estimator, per episode."""
    out = []
    for ep in episodes:
        rewards = [t.reward for t in ep.turns]
        next_value = critic.value(ep.final_prompt).item() if ep.truncated and cfg.bootstrap_truncated else 0.0
        last = final_value(ep.truncated, next_value, cfg.bootstrap_truncated)
        if cfg.gae == TURN:
            values = [critic.value(t.prompt).item() for t in ep.turns]
            adv = turn_level_gae(rewards, values, cfg.gamma, cfg.lam, last)
            per_token = turn_advantages_per_token(adv, [len(t.token_ids) for t in ep.turns])
            old_values = [[v] for v in values]
        else:
            old_values = [critic.token_values(t.prompt, t.token_ids).tolist() for t in ep.turns]
            estimator = token_level_gae if cfg.gae == TOKEN else bi_level_gae
            per_token = estimator(rewards, old_values, cfg.gamma, cfg.lam, cfg.token_gamma, cfg.token_lam, last)
        for turn, a, v in zip(ep.turns, per_token, old_values):
            a, v = torch.tensor(a), torch.tensor(v)
            ret = (a[:1] if cfg.gae == TURN else a) + v
            out.append(Experience(turn.prompt, turn.token_ids, torch.tensor(turn.logprobs), a, v, ret))
    return out


def whiten_advantages(batch: Sequence[Experience], procs: Processes) -> list[Experience]:
    """Advantages shifted and scaled to mean 0, std 1 over every response token of the iteration. Without
    it a critic that overestimates makes every advantage negative, and the update pushes down each sampled
    token, format tokens included (docs/results.md, "Actor rate, temperature, whitening")."""
    flat = torch.cat([e.advantages for e in batch]) if batch else torch.zeros(0)
    n, total, squares = procs.all_sum(float(flat.numel()), flat.sum().item(), (flat ** 2).sum().item())
    mean = total / n
    std = math.sqrt(max(squares / n - mean ** 2, 0.0))
    return [dataclasses.replace(e, advantages=(e.advantages - mean) / (std + 1e-8)) for e in batch]


def explained_variance(batch: Sequence[Experience], procs: Processes) -> float:
    """1 - Var(R - V) / Var(R) over the value targets of the iteration (turns, or tokens for the token-level
    estimators), all processes: 1 is a critic that predicts every return, 0 or less one that predicts
    none, and then the advantages are the returns less a constant, which grade the layout as much as the
    action."""
    returns = torch.cat([e.returns for e in batch]) if batch else torch.zeros(0)
    residual = returns - (torch.cat([e.old_values for e in batch]) if batch else torch.zeros(0))
    n, r, r2, d, d2 = procs.all_sum(float(returns.numel()), returns.sum().item(), (returns ** 2).sum().item(),
                                   residual.sum().item(), (residual ** 2).sum().item())
    var_returns = r2 / n - (r / n) ** 2
    return 1.0 - (d2 / n - (d / n) ** 2) / var_returns if var_returns > 0 else math.nan


def varied_layouts(episodes: Sequence[EpisodeRecord], procs: Processes) -> set[tuple[str, int]]:
    """The layouts whose rollout episodes, all processes together, ended with more than one task return
    (the success and subgoal terms, undiscounted). The filter's premise: where every episode of a layout
    ended alike, no sampled choice changed the outcome, so its advantages are the critic's residuals or the
    layout's offset. At the high level the premise did not hold up: steps without those layouts moved
    them (docs/lab/ppo-learning.md, "Only the layouts that vary")."""
    returns: dict[tuple[str, int], set[float]] = {}
    for share in procs.gather([(ep.subset, ep.index, sum(t.reward_terms[0] + t.reward_terms[1] for t in ep.turns))
                               for ep in episodes]):
        for subset, index, value in share:
            returns.setdefault((subset, index), set()).add(round(value, 6))
    return {layout for layout, seen in returns.items() if len(seen) > 1}


def critic_values(critic: Critic, exp: Experience, gae: str) -> torch.Tensor:
    return critic.value(exp.prompt)[None] if gae == TURN else critic.token_values(exp.prompt, exp.token_ids)


def step(optimizer, params: list, procs: Processes, max_grad_norm: float) -> None:
    """Sum the processes' gradients, clip the whole mini-batch's gradient, step."""
    procs.sum_gradients(params)
    torch.nn.utils.clip_grad_norm_(params, max_grad_norm)
    optimizer.step()


def update_critic(critic: Critic, optimizer, batch: Sequence[Experience], cfg: PPOConfig, procs: Processes) -> float:
    """One value step on a mini-batch, of which ``batch`` is this process's share (perhaps empty). As in
    the actor's step, each turn's part of the mean is backpropagated on its own: memory holds one turn's
    graph, whatever the mini-batch."""
    params = [p for p in critic.parameters() if p.requires_grad]
    optimizer.zero_grad()
    n = sum(len(e.old_values) for e in batch)      # turns, or tokens for the token-level estimators
    (n_all,) = procs.all_sum(n)
    loss_sum = 0.0
    for e in batch:
        loss = value_loss(critic_values(critic, e, cfg.gae), e.old_values, e.returns - e.old_values, cfg.value_clip)
        weight = len(e.old_values)                  # this turn's share of n
        (loss * weight / n_all).backward()
        loss_sum += loss.item() * weight
    step(optimizer, params, procs, cfg.max_grad_norm)
    (loss_all,) = procs.all_sum(loss_sum)
    return loss_all / n_all


def update_actor(actor: HFPolicy, reference: HFPolicy | None, optimizer, batch: Sequence[Experience],
                 cfg: PPOConfig, procs: Processes) -> dict[str, float]:
    """One policy step on a mini-batch, of which ``batch`` is this process's share (perhaps empty). The
    loss is a mean over turns (or tokens), so each turn's part is backpropagated on its own and the
    gradients add up: memory holds one turn's graph, whatever the mini-batch."""
    params = [p for p in actor.model.parameters() if p.requires_grad]
    optimizer.zero_grad()
    tokens = sum(len(e.token_ids) for e in batch)
    n = tokens if cfg.token_mean else len(batch)   # what the loss averages over
    n_all, tokens_all = procs.all_sum(n, tokens)
    sums = [0.0] * 4
    for e in batch:
        new, logits = actor.score_response(e.prompt, e.token_ids, cfg.temperature, cfg.top_p)
        pg_loss, stats = policy_loss([new], [e.old_logprobs], [e.advantages], cfg.clip, cfg.token_mean)
        ent = entropy([logits], cfg.token_mean)
        loss = pg_loss - cfg.entropy_coef * ent
        if reference is not None:
            with torch.no_grad():
                ref = reference.response_logprobs(e.prompt, e.token_ids, cfg.temperature, cfg.top_p)
            loss = loss + cfg.kl_coef * kl_to_reference([new], [ref], cfg.token_mean)
        weight = len(e.token_ids) if cfg.token_mean else 1      # this turn's share of n
        (loss * weight / n_all).backward()
        sums = [sums[0] + pg_loss.item() * weight, sums[1] + ent.item() * weight,
                sums[2] + stats.clip_fraction * len(e.token_ids), sums[3] + stats.approx_kl * len(e.token_ids)]
    pg, ent_, clipped, kl = procs.all_sum(*sums)
    metrics = {"policy_loss": pg / n_all, "entropy": ent_ / n_all, "clip_fraction": clipped / tokens_all,
               "approx_kl": kl / tokens_all}
    # Every process sees the same summed KL, so all of them take this step or none does.
    metrics["kl_stop"] = float(cfg.target_kl > 0 and metrics["approx_kl"] > cfg.target_kl)
    if not metrics["kl_stop"]:
        step(optimizer, params, procs, cfg.max_grad_norm)
    return metrics


def minibatches(items: Sequence[Experience], size: int, rng: random.Random, procs: Processes) -> list[list[Experience]]:
    """This process's share of each mini-batch of ``size`` turns: its own turns, shuffled, in chunks of
    size / world. Every process takes part in as many mini-batches as the one that has the most."""
    share = max(1, math.ceil(size / procs.world))
    order = list(range(len(items)))
    rng.shuffle(order)
    chunks = [[items[i] for i in order[k:k + share]] for k in range(0, len(order), share)]
    most = max(procs.gather(len(chunks)))
    return chunks + [[] for _ in range(most - len(chunks))]


@torch.no_grad()
def fit_value_head(critic: Critic, batch: Sequence[Experience], ridge: float, procs: Processes) -> None:
    """The closed-form start of the critic warm-up: one head fitted to every process's turns, V(x_t) to
    its target (the first token's, for the token-level estimators), so all processes hold the same head."""
    mine = [(critic.states(critic.build_inputs(e.prompt))[0].cpu(), e.returns[0].item()) for e in batch]
    pairs = [pair for share in procs.gather(mine) for pair in share]
    critic.fit_head(torch.stack([s for s, _ in pairs]), torch.tensor([t for _, t in pairs]), ridge)


def update(iteration: int, episodes: Sequence[EpisodeRecord], actor: HFPolicy, critic: Critic,
           reference: HFPolicy | None, actor_opt, critic_opt, cfg: PPOConfig, rng: random.Random,
           procs: Processes) -> list[dict]:
    """The update phase of one iteration; the metrics of each mini-batch step, and the explained variance
    of the critic that scored the rollout.

    Critic warm-up: the initial rollout trains only the critic, and the actor first moves on the next
    rollout. Advantages scored by a critic just fitted to these very turns would be its residuals on
    them, close to zero and mostly noise. For the same reason the advantages, values and targets are
    computed once per rollout, before any step, and every epoch reuses them (as CleanRL does).

    Every forward of the phase (values, re-scored log-probs, losses) runs under bf16 autocast where
    ``cfg.bf16`` says so; the rollout generated in the weights' own dtype, so re-scoring moves a token's
    log-prob a little (a ratio drift far inside the clip: docs/results.md, "Estimators and precision")."""
    on = cfg.bf16 == "on" or (cfg.bf16 == "auto" and native_bf16(str(actor.device)))
    with torch.autocast(actor.device.type, dtype=torch.bfloat16, enabled=on):
        return _update(iteration, episodes, actor, critic, reference, actor_opt, critic_opt, cfg, rng, procs)


def _update(iteration: int, episodes: Sequence[EpisodeRecord], actor: HFPolicy, critic: Critic,
           reference: HFPolicy | None, actor_opt, critic_opt, cfg: PPOConfig, rng: random.Random,
           procs: Processes) -> list[dict]:
    """The body of update(), under its precision."""
    batch = experiences(episodes, critic, cfg)
    losses: list[dict] = [{"explained_variance": explained_variance(batch, procs)}]
    if iteration == 0 and cfg.critic_fit > 0:
        fit_value_head(critic, batch, cfg.critic_fit, procs)
        batch = experiences(episodes, critic, cfg)   # advantages and targets from the fitted head
    if iteration == 0 and cfg.critic_warmup > 0:
        for k in range(cfg.critic_warmup):
            batch = batch if k == 0 else experiences(episodes, critic, cfg)   # targets from the fitted critic
            losses += [{"value_loss": update_critic(critic, critic_opt, mb, cfg, procs)}
                       for mb in minibatches(batch, cfg.minibatch_turns, rng, procs)]
        return losses
    if cfg.drop_settled:
        varied = varied_layouts(episodes, procs)
        batch = [e for e, layout in zip(batch, [(ep.subset, ep.index) for ep in episodes for _ in ep.turns])
                 if layout in varied]
    losses[0]["update_turns"] = procs.all_sum(float(len(batch)))[0]
    if not losses[0]["update_turns"]:
        return losses
    if cfg.norm_adv:
        batch = whiten_advantages(batch, procs)
    actor.model.train()
    kl_stopped = False
    for _ in range(cfg.update_epochs):
        for mb in minibatches(batch, cfg.minibatch_turns, rng, procs):
            metrics = {}
            if not kl_stopped:
                metrics = update_actor(actor, reference, actor_opt, mb, cfg, procs)
                kl_stopped = bool(metrics["kl_stop"])
            metrics["value_loss"] = update_critic(critic, critic_opt, mb, cfg, procs)
            losses.append(metrics)
    return losses


def iteration_metrics(iteration: int, episodes: Sequence[EpisodeRecord], losses: list[dict], rollout_s: float,
                      update_s: float, retries: int) -> dict:
    turns = [t for ep in episodes for t in ep.turns]
    returns = [sum(t.reward for t in ep.turns) for ep in episodes]
    mean = lambda xs: float(np.mean(xs)) if len(xs) else math.nan  # noqa: E731
    row = {"iteration": iteration, "episodes": len(episodes), "retries": retries, "success": mean([ep.success for ep in episodes]),
           "mean_return": mean(returns),
           "r_success": mean([sum(t.reward_terms[0] for t in ep.turns) for ep in episodes]),
           "r_subgoal": mean([sum(t.reward_terms[1] for t in ep.turns) for ep in episodes]),
           "r_behavior": mean([sum(t.reward_terms[2] for t in ep.turns) for ep in episodes]),
           "turns": len(turns), "tokens_per_turn": mean([len(t.token_ids) for t in turns]),
           "parse_ok": mean([t.parse_ok for t in turns]),
           "turns_per_s": len(turns) / rollout_s if rollout_s > 0 else math.nan,
           "rollout_s": round(rollout_s, 3), "update_s": round(update_s, 3)}
    for key in ("policy_loss", "value_loss", "entropy", "clip_fraction", "approx_kl", "explained_variance",
                "update_turns"):
        row[key] = mean([m[key] for m in losses if key in m])
    row["actor_steps"] = sum(1 for m in losses if m.get("kl_stop") == 0.0)
    return row


def episode_line(iteration: int, ep: EpisodeRecord) -> dict:
    """One rollout episode as a line of OUT/episodes.jsonl: which layout it played and what it earned, so
    the return's spread can be split between layouts and within one (an iteration row averages it away)."""
    return {"iteration": iteration, "episode_id": ep.episode_id, "namespace": ep.namespace, "subset": ep.subset,
            "index": ep.index, "success": ep.success, "truncated": ep.truncated, "turns": len(ep.turns),
            "return": sum(t.reward for t in ep.turns),
            "reward_terms": [sum(t.reward_terms[i] for t in ep.turns) for i in range(3)],
            "parsed_turns": sum(t.parse_ok for t in ep.turns)}


def append_episodes(path: Path, iteration: int, episodes: Sequence[EpisodeRecord]) -> None:
    """Lines of iterations before ``iteration`` are kept, later ones dropped: a resumed run replays them."""
    kept = [line for line in (path.read_text().splitlines() if path.exists() else [])
            if json.loads(line)["iteration"] < iteration]
    lines = kept + [json.dumps(episode_line(iteration, ep)) for ep in episodes]
    path.write_text("".join(f"{line}\n" for line in lines))


def save_checkpoint(folder: RunFolder, actor: HFPolicy, critic: Critic, actor_opt, critic_opt, rng: random.Random,
                    iteration: int, rows: list[dict], procs: Processes) -> None:
    """Everything the next iteration depends on, as OUT/checkpoint. The weights and optimizers are the same
    in every process; the random generators are each process's own."""
    rngs = procs.gather({"python_rng": rng.getstate(), "torch_rng": torch.get_rng_state()})
    if not procs.main:
        return
    with folder.checkpoint("checkpoint") as tmp:
        save_policy(actor, tmp / "actor")
        critic.save_pretrained(tmp / "critic")
        torch.save({"actor_optimizer": actor_opt.state_dict(), "critic_optimizer": critic_opt.state_dict(),
                    "rngs": rngs, "world_size": procs.world, "next_iteration": iteration + 1, "rows": rows},
                   tmp / STATE_FILE)


def slim(episode: EpisodeRecord) -> EpisodeRecord:
    """The episode without its prompts (images), for the metrics of all processes on the main one."""
    return dataclasses.replace(episode, final_prompt=None,
                               turns=[dataclasses.replace(t, prompt=None) for t in episode.turns])


def plot_curves(folder: RunFolder, rows: Sequence[dict]) -> None:
    """curves.png: success, return and both losses against the iteration, beside metrics.csv."""
    folder.plot("curves.png", rows, x=lambda r: r["iteration"] + 1, xlabel="PPO iteration",
                panels=[("success", "success rate"), ("mean_return", "mean return"), ("policy_loss", "policy loss"),
                        ("value_loss", "value loss")],
                title=f"PPO, {len(rows)} iterations, {sum(r['episodes'] for r in rows)} episodes")


def check_config(cfg: PPOConfig, world: int) -> None:
    """Refuse settings that cannot run, before a model is loaded or a graph started."""
    if cfg.suite not in ("low", "high"):
        raise InputError(f"suite must be low or high, not {cfg.suite!r}")
    parse_loggers(cfg.logger)
    if cfg.lora_rank < 0:
        raise InputError(f"lora_rank must be 0 (full fine-tuning) or more, not {cfg.lora_rank}")
    for name in ("envs", "iterations", "minibatch_turns", "update_epochs", "max_new_tokens"):
        if getattr(cfg, name) < 1:
            raise InputError(f"{name} must be at least 1, not {getattr(cfg, name)}")
    if cfg.gae not in ESTIMATORS:
        raise InputError(f"gae must be one of {', '.join(ESTIMATORS)}, not {cfg.gae!r}")
    if cfg.reward not in REWARDS:
        raise InputError(f"reward must be one of {', '.join(REWARDS)}, not {cfg.reward!r}")
    check_episodes(cfg.subsets, cfg.first_index, max(1, cfg.train_episodes), "train")
    if cfg.drop_settled and not 0 < cfg.train_episodes < (cfg.episodes_per_iteration or cfg.envs * world):
        raise InputError("--drop-settled compares the episodes of a layout within one rollout: set --train-episodes "
                         "to fewer layouts than --episodes-per-iteration plays")
    check_checkpoint(cfg.model)


def load_models(cfg: PPOConfig, procs: Processes, checkpoint: Path) -> tuple[HFPolicy, Critic]:
    """Actor and critic from the EPL model, or from the checkpoint when resuming. A LoRA run starts both from
    the EPL model with fresh adapters (the critic's head trains in full) and, resuming, loads them back."""
    source = checkpoint if cfg.resume and not cfg.lora_rank else None
    settings = dict(device=procs.device, freeze_vision=cfg.freeze_vision, dtype=cfg.dtype)
    actor = HFPolicy(HFPolicyConfig(model=str(source / "actor" if source else cfg.model), **settings))
    critic = Critic(source / "critic" if source else cfg.model, **settings)
    if cfg.lora_rank:
        for policy, name in ((actor, "actor"), (critic.backbone, "critic")):
            add_adapters(policy, cfg.lora_rank)
            if cfg.resume:
                load_trainable(policy, checkpoint / name)
        if cfg.resume:
            critic.load_head(checkpoint / "critic")
    return actor, critic


def train(cfg: PPOConfig) -> list[dict]:
    """Run cfg.iterations PPO iterations; returns the metrics rows (also in OUT/metrics.csv)."""
    procs = init_processes()
    folder = RunFolder(cfg.out)
    out, checkpoint = folder.path, folder.path / "checkpoint"
    check_config(cfg, procs.world)
    if cfg.resume and not (checkpoint / STATE_FILE).exists():
        raise InputError(f"--resume: no checkpoint in {checkpoint}")
    if procs.main:
        folder.create().write_json("ppo_config.json", dataclasses.asdict(cfg))
    events = TensorBoardLog(out, cfg.logger if procs.main else "csv")
    torch.manual_seed(cfg.seed + procs.rank)
    rng = random.Random(cfg.seed + 1_000_003 * procs.rank)
    actor, critic = load_models(cfg, procs, checkpoint)
    reference = HFPolicy(HFPolicyConfig(model=cfg.model, device=procs.device, dtype=cfg.dtype)) \
        if cfg.kl_coef > 0 else None
    actor_opt = torch.optim.AdamW([p for p in actor.model.parameters() if p.requires_grad], lr=cfg.actor_lr)
    critic_opt = torch.optim.AdamW([p for p in critic.parameters() if p.requires_grad], lr=cfg.critic_lr)
    rows: list[dict] = []
    first_iteration = 0
    if cfg.resume:
        state = torch.load(checkpoint / STATE_FILE, weights_only=True)
        if state["world_size"] != procs.world:
            raise InputError(f"--resume: {checkpoint} was written by {state['world_size']} process(es), this run "
                             f"has {procs.world}; the episode split and the random streams depend on it")
        actor_opt.load_state_dict(state["actor_optimizer"])
        critic_opt.load_state_dict(state["critic_optimizer"])
        rng.setstate(state["rngs"][procs.rank]["python_rng"])
        torch.set_rng_state(state["rngs"][procs.rank]["torch_rng"])
        first_iteration, rows = state["next_iteration"], state["rows"]
    sampling = SamplingOptions(max_new_tokens=cfg.max_new_tokens, temperature=cfg.temperature, top_p=cfg.top_p)
    namespaces = [f"/ppo{procs.rank * cfg.envs + i}" for i in range(cfg.envs)]
    mine = len(episode_specs(cfg, 0, procs))
    bar = tqdm(total=cfg.iterations * mine, initial=first_iteration * mine, desc="PPO", unit="episode",
               disable=not (cfg.progress and procs.main), dynamic_ncols=True)
    with environments(graph_nodes(cfg), namespaces, workdir=out / "graphs", node_name=f"ppo_trainer{procs.rank}") as envs, \
            contextlib.ExitStack() as bags:
        if cfg.record:
            for env in envs:
                bag = out / "rollouts" / f"{env.namespace.strip('/')}_from{first_iteration}"
                env.recorder = bags.enter_context(recording(bag, env.namespace))
                wait_for_recorder(env.client, env.recorder)
        for iteration in range(first_iteration, cfg.iterations):
            start = time.monotonic()
            actor.model.eval()
            retried = sum(env.retries for env in envs)
            bar.set_postfix_str(f"iteration {iteration + 1}: rollout", refresh=True)
            episodes = collect(actor, envs, episode_specs(cfg, iteration, procs),
                               dataclasses.replace(sampling, seed=cfg.seed * 100_003 + iteration + 7919 * procs.rank),
                               cfg.turn_timeout_s, on_episode=lambda _: bar.update(1))
            rollout_s = time.monotonic() - start
            bar.set_postfix_str(f"iteration {iteration + 1}: update", refresh=True)
            start = time.monotonic()
            losses = update(iteration, episodes, actor, critic, reference, actor_opt, critic_opt, cfg, rng, procs)
            for env in envs:
                env.publish_training_step(iteration + 1)
            update_s = time.monotonic() - start
            everyone = procs.gather(([slim(ep) for ep in episodes], rollout_s, sum(env.retries for env in envs) - retried))
            played = [ep for eps, _, _ in everyone for ep in eps]
            rows.append(iteration_metrics(iteration, played, losses, max(r for _, r, _ in everyone), update_s,
                                          sum(n for _, _, n in everyone)))
            if procs.main:
                folder.write_csv("metrics.csv", rows)
                events.write(rows[-1], iteration + 1)
                append_episodes(out / "episodes.jsonl", iteration, played)
                plot_curves(folder, rows)
                bar.write(f"[ppo] iteration {iteration + 1}/{cfg.iterations}: success {rows[-1]['success']:.2f}, "
                          f"return {rows[-1]['mean_return']:+.2f}, {rows[-1]['turns']} turns "
                          f"({rows[-1]['turns_per_s']:.1f}/s), update {rows[-1]['update_s']:.1f} s")
            if cfg.save_interval and (iteration + 1) % cfg.save_interval == 0 or iteration + 1 == cfg.iterations:
                save_checkpoint(folder, actor, critic, actor_opt, critic_opt, rng, iteration, rows, procs)
        if cfg.record:
            time.sleep(1.0)  # the last rewards reach the recorders too
    bar.close()
    events.close()
    procs.finish()
    return rows
