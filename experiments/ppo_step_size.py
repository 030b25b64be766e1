"""Does one step along a rollout's policy gradient raise success? Steps of a few sizes and two shapes.

Thirteen low-level PPO configurations lowered rollout success or left it flat (docs/lab/ppo-learning.md, issue 11),
the last one with each actor step on a whole 120-episode rollout, where `ppo_gradient_signal.py` finds a
third of the gradient's squared norm to be signal. This asks the question of the first step alone,
through the graph: one rollout of the EPL policy gives the gradient of PPO's policy loss at ratio 1
(`update_actor`'s own, with each turn graded by its whitened discounted return: the critic adds little,
docs/lab/ppo-learning.md), and each variant of the policy after one step is scored on one more rollout with the
same episodes and sampling seed as the unchanged policy:

- `sgd N`: the weights moved against the gradient by a step of norm N (the gradient's direction);
- `adamw LR`: one step of the trainer's AdamW at rate LR. Its first step divides each weight's gradient by
  its own magnitude, so every weight moves by about LR whatever its share of signal (sign descent).

    PYTHONPATH=. .venv/bin/python experiments/ppo_step_size.py --model runs/ppo_learn15/low_seed0/epl \\
        --out runs/step_size --episodes 120
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import torch

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import SamplingOptions
from trainer.rl.advantages import turn_level_gae
from trainer.run.processes import init_processes
from trainer.rl.config import PPOConfig
from trainer.rl.ppo import Experience, episode_specs, graph_nodes, update_actor, whiten_advantages
from trainer.rl.rollout import collect, environments


def return_graded(episodes, gamma: float) -> list[Experience]:
    """Each turn graded by its discounted return (turn-level GAE with every value 0 and lambda 1)."""
    out = []
    for ep in episodes:
        returns = turn_level_gae([t.reward for t in ep.turns], [0.0] * len(ep.turns), gamma, 1.0)
        out += [Experience(t.prompt, t.token_ids, torch.tensor(t.logprobs), torch.full((len(t.token_ids),), g),
                           torch.zeros(1), torch.tensor([g])) for t, g in zip(ep.turns, returns, strict=True)]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", required=True, help="EPL checkpoint the steps start from")
    ap.add_argument("--out", required=True, help="folder for the graphs' logs and step_size.json")
    ap.add_argument("--episodes", type=int, default=120, help="episodes of the gradient's and of each score's rollout")
    ap.add_argument("--train-episodes", type=int, default=10, help="layouts the rollouts cycle through")
    ap.add_argument("--sgd-norms", type=float, nargs="*", default=[0.05, 0.18], help="step norms along the gradient")
    ap.add_argument("--adamw-lrs", type=float, nargs="*", default=[2e-4], help="rates of one AdamW step")
    ap.add_argument("--temperature", type=float, default=0.5, help="rollout sampling temperature")
    ap.add_argument("--max-new-tokens", type=int, default=456, help="response length limit per turn")
    args = ap.parse_args()
    # No entropy bonus and no clipping: the gradient is the policy loss's alone, as the step sizes assume.
    cfg = dataclasses.replace(PPOConfig(), model=args.model, out=args.out, suite="low", envs=2,
                              episodes_per_iteration=args.episodes, train_episodes=args.train_episodes,
                              temperature=args.temperature, reward="subgoal", entropy_coef=0.0,
                              max_grad_norm=float("inf"), max_new_tokens=args.max_new_tokens, record=False)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    procs = init_processes()
    torch.manual_seed(cfg.seed)
    actor = HFPolicy(HFPolicyConfig(model=cfg.model, device=procs.device, freeze_vision=False))
    params = [p for p in actor.model.parameters() if p.requires_grad]
    start = [p.detach().clone() for p in params]
    sampling = SamplingOptions(max_new_tokens=cfg.max_new_tokens, temperature=cfg.temperature, top_p=cfg.top_p)
    specs = episode_specs(cfg, 0, procs)
    results = []
    with environments(graph_nodes(cfg), ["/step0", "/step1"], workdir=out / "graphs", node_name="step_size") as envs:

        def rollout(seed: int) -> dict:
            actor.model.eval()
            episodes = collect(actor, envs, specs, dataclasses.replace(sampling, seed=seed), cfg.turn_timeout_s)
            turns = [t for ep in episodes for t in ep.turns]
            return {"episodes": episodes, "success": sum(ep.success for ep in episodes) / len(episodes),
                    "mean_return": sum(t.reward for t in turns) / len(episodes),
                    "parse_ok": sum(t.parse_ok for t in turns) / len(turns)}

        measured = rollout(seed=1)
        print(f"[step] gradient rollout: success {measured['success']:.3f}", flush=True)
        batch = whiten_advantages(return_graded(measured["episodes"], cfg.gamma), procs)
        actor.model.train()
        update_actor(actor, None, torch.optim.SGD(params, lr=0.0), batch, cfg, procs)   # leaves the gradient
        grads = [torch.zeros_like(p) if p.grad is None else p.grad.detach().clone() for p in params]
        norm = torch.sqrt(sum((g ** 2).sum() for g in grads)).item()
        variants = [("none", 0.0)] + [("sgd", n) for n in args.sgd_norms] + [("adamw", lr) for lr in args.adamw_lrs]
        for kind, size in variants:
            with torch.no_grad():
                for p, s in zip(params, start):
                    p.copy_(s)
                if kind == "sgd":
                    for p, g in zip(params, grads):
                        p.sub_(g, alpha=size / norm)
            if kind == "adamw":
                for p, g in zip(params, grads):
                    p.grad = g.clone()
                torch.optim.AdamW(params, lr=size).step()
            moved = torch.sqrt(sum(((p.detach() - s) ** 2).sum() for p, s in zip(params, start))).item()
            cosine = (sum(((s - p.detach()) * g).sum() for p, s, g in zip(params, start, grads)).item()
                      / (moved * norm) if moved > 0 else 0.0)
            scored = rollout(seed=2)
            results.append({"step": kind, "size": size, "moved_norm": moved, "cosine_with_gradient": cosine,
                            **{k: scored[k] for k in ("success", "mean_return", "parse_ok")}})
            print(f"[step] {kind} {size:g}: moved {moved:.4f} (cosine with the gradient {cosine:+.3f}), "
                  f"success {scored['success']:.3f}, return {scored['mean_return']:+.2f}, "
                  f"parse_ok {scored['parse_ok']:.3f}", flush=True)
    (out / "step_size.json").write_text(json.dumps({
        "model": cfg.model, "episodes": args.episodes, "gradient_norm": norm,
        "gradient_rollout": {k: measured[k] for k in ("success", "mean_return", "parse_ok")},
        "steps": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()
