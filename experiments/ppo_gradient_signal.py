"""How much of a PPO policy gradient is signal? Independent rollouts of one fixed policy, compared.

Twelve low-level PPO configurations lowered rollout success or left it flat (docs/lab/ppo-learning.md, issue 11),
faster the larger the actor's rate. Two causes fit that: the update follows a wrong direction, or it
follows mostly sampling noise, which moves a policy fitted to demonstrations off its fit. This tells them
apart without training. It plays one warm-up rollout of the EPL policy to fit the critic (as `era train
ppo` does), then K more rollouts of the same, unchanged policy. For each rollout, split into two halves
of whole episodes, it computes the actor's gradient of PPO's policy loss at ratio 1 (the first step of
an update) with the advantages PPO would use. For gradients g_k = s + e_k of independent halves of n
episodes each, the mean dot product of two different halves estimates |s|^2, and the mean |g_k|^2
estimates |s|^2 + noise / n. Their ratio gives the rollout batch at which signal and noise are equal.
The same is done with each turn's discounted return in place of its advantage (whitened, so the
baseline is the batch mean): what the critic adds.

    PYTHONPATH=. .venv/bin/python experiments/ppo_gradient_signal.py --model runs/ppo_learn14/low_seed0/epl \\
        --out runs/grad_signal --rollouts 4 --episodes 40
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import random
from pathlib import Path

import torch

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import SamplingOptions
from trainer.rl.advantages import turn_level_gae
from trainer.rl.critic import Critic
from trainer.run.processes import init_processes
from trainer.rl.config import PPOConfig
from trainer.rl.ppo import episode_specs, experiences, graph_nodes, update, whiten_advantages
from trainer.rl.ppo_loss import policy_loss
from trainer.rl.rollout import collect, environments


def gradient(actor: HFPolicy, batch, cfg: PPOConfig) -> torch.Tensor:
    """The flattened gradient of the policy loss over ``batch`` as one mini-batch, accumulated a turn at a
    time (the loss is a mean over turns) so that no more than one turn's graph is held."""
    params = [p for p in actor.model.parameters() if p.requires_grad]
    actor.model.zero_grad()
    for e in batch:
        new = actor.score_response(e.prompt, e.token_ids, cfg.temperature, cfg.top_p)[0]
        loss, _ = policy_loss([new], [e.old_logprobs], [e.advantages], cfg.clip)
        (loss / len(batch)).backward()
    return torch.cat([(p.grad if p.grad is not None else torch.zeros_like(p)).flatten() for p in params])


def signal(grads: list[torch.Tensor], episodes_per_half: int) -> dict:
    dots = [float(a @ b) for i, a in enumerate(grads) for b in grads[i + 1:]]
    squares = [float(g @ g) for g in grads]
    cosines = [float(a @ b / (a.norm() * b.norm())) for i, a in enumerate(grads) for b in grads[i + 1:]]
    s2, g2 = sum(dots) / len(dots), sum(squares) / len(squares)
    return {"signal_sq": s2, "grad_sq": g2, "mean_cosine": sum(cosines) / len(cosines),
            "cosines": cosines, "episodes_for_equal_signal_and_noise":
                episodes_per_half * (g2 - s2) / s2 if s2 > 0 else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", required=True, help="EPL checkpoint: actor and critic start from it")
    ap.add_argument("--out", required=True, help="folder for the graphs' logs and signal.json")
    ap.add_argument("--rollouts", type=int, default=4, help="rollouts of the fixed policy after the warm-up")
    ap.add_argument("--episodes", type=int, default=40, help="episodes per rollout (two halves of whole episodes)")
    ap.add_argument("--train-episodes", type=int, default=10, help="layouts the rollouts cycle through")
    ap.add_argument("--critic-warmup", type=int, default=10, help="critic passes over the warm-up rollout")
    ap.add_argument("--max-new-tokens", type=int, default=456, help="response length limit per turn")
    ap.add_argument("--temperature", type=float, default=0.5, help="rollout sampling temperature")
    ap.add_argument("--lam", type=float, default=0.9, help="GAE lambda")
    ap.add_argument("--suite", default="low", choices=["low", "high"], help="task level")
    ap.add_argument("--reward", default="subgoal", help="reward components (as `era train ppo --reward`)")
    ap.add_argument("--critic-fit", type=float, default=0.0,
                    help="ridge penalty of the least-squares head fit before the warm-up (0 = off)")
    args = ap.parse_args()
    cfg = dataclasses.replace(PPOConfig(), model=args.model, out=args.out, suite=args.suite, envs=2,
                              episodes_per_iteration=args.episodes, train_episodes=args.train_episodes,
                              critic_warmup=args.critic_warmup, critic_fit=args.critic_fit,
                              temperature=args.temperature, lam=args.lam, reward=args.reward, norm_adv=True,
                              minibatch_turns=64, critic_lr=1e-3,
                              max_new_tokens=args.max_new_tokens, record=False)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    procs = init_processes()
    torch.manual_seed(cfg.seed)
    rng = random.Random(cfg.seed)
    actor = HFPolicy(HFPolicyConfig(model=cfg.model, device=procs.device, freeze_vision=False))
    critic = Critic(Path(cfg.model), device=procs.device, freeze_vision=False)
    critic_opt = torch.optim.AdamW([p for p in critic.parameters() if p.requires_grad], lr=cfg.critic_lr)
    sampling = SamplingOptions(max_new_tokens=cfg.max_new_tokens, temperature=cfg.temperature, top_p=cfg.top_p)
    halves = {"critic": [], "mean_baseline": []}
    successes = []
    with environments(graph_nodes(cfg), ["/grad0", "/grad1"], workdir=out / "graphs", node_name="grad_signal") as envs:
        for iteration in range(args.rollouts + 1):
            actor.model.eval()
            episodes = collect(actor, envs, episode_specs(cfg, iteration, procs),
                               dataclasses.replace(sampling, seed=cfg.seed * 100_003 + iteration), cfg.turn_timeout_s)
            successes.append(sum(ep.success for ep in episodes) / len(episodes))
            print(f"[signal] rollout {iteration}: success {successes[-1]:.3f}, "
                  f"{sum(len(ep.turns) for ep in episodes)} turns", flush=True)
            if iteration == 0:
                update(0, episodes, actor, critic, None, None, critic_opt, cfg, rng, procs)
                continue
            half = len(episodes) // 2
            for part in (episodes[:half], episodes[half:]):
                scored = experiences(part, critic, cfg)
                # The same turns graded by their discounted return (whitened: a constant baseline).
                # With every value 0 and lambda 1, turn-level GAE is the discounted return.
                returns = [g for ep in part for g in
                           turn_level_gae([t.reward for t in ep.turns], [0.0] * len(ep.turns), cfg.gamma, 1.0)]
                raw = [dataclasses.replace(e, advantages=torch.full_like(e.advantages, g))
                       for e, g in zip(scored, returns, strict=True)]
                actor.model.train()
                halves["critic"].append(gradient(actor, whiten_advantages(scored, procs), cfg))
                halves["mean_baseline"].append(gradient(actor, whiten_advantages(raw, procs), cfg))
    result = {"model": cfg.model, "episodes_per_half": args.episodes // 2, "rollout_success": successes,
              **{name: signal(g, args.episodes // 2) for name, g in halves.items()}}
    (out / "signal.json").write_text(json.dumps(result, indent=2) + "\n")
    for name in halves:
        r = result[name]
        print(f"[signal] {name}: mean cosine between halves {r['mean_cosine']:+.3f}, |s|^2 / E|g|^2 "
              f"{r['signal_sq'] / r['grad_sq']:.3f}, episodes for signal = noise "
              f"{r['episodes_for_equal_signal_and_noise']}", flush=True)


if __name__ == "__main__":
    main()
