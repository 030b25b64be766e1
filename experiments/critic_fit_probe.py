"""Can the critic's view of a turn predict its return, and how fast do gradient steps on the head find it?

At the high level the critic explained none of the return's variance in any PPO run, though about 70 %
of it lies between layouts, which the critic sees (experiments/return_split.py). This tells a critic that
cannot see the difference from one whose optimiser does not find it. It plays R rollouts of one fixed
policy with a PPO run's settings (iterations 0, 1, ... of `era train ppo`, the same seeds), reads the
state the value head sees at every turn (the EPL backbone's, unchanged), and fits the value targets of
the first rollout (the λ-returns under a zero head, what the first update regresses on) three ways:

- the layout's mean target (what a critic that only tells the layouts apart could know at best);
- the head by ridge least squares, as `--critic-fit` does;
- the head from zero by AdamW steps on mini-batches, as the warm-up does, with the backbone held fixed.

Each is scored on the other rollouts by 1 - Var(target - prediction) / Var(target).

    PYTHONPATH=. .venv/bin/python experiments/critic_fit_probe.py \\
        --config runs/ppo_high_all/high_seed1/ppo/ppo_config.json --out runs/critic_probe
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
from trainer.rl.critic import Critic
from trainer.run.processes import init_processes
from trainer.rl.config import PPOConfig
from trainer.rl.ppo import episode_specs, graph_nodes
from trainer.rl.rollout import collect, environments


def explained(targets: torch.Tensor, predictions: torch.Tensor) -> float:
    return 1.0 - float((targets - predictions).var(unbiased=False) / targets.var(unbiased=False))


def head_steps(states: torch.Tensor, targets: torch.Tensor, lr: float, batch: int, checkpoints: list[int],
               max_grad_norm: float, seed: int) -> dict[int, torch.nn.Linear]:
    """A zero head trained by AdamW on the value loss (no clip: the targets do not move), a copy at each
    step count in ``checkpoints``."""
    head = torch.nn.Linear(states.shape[1], 1)
    torch.nn.init.zeros_(head.weight)
    torch.nn.init.zeros_(head.bias)
    optimizer = torch.optim.AdamW(head.parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed)
    copies = {}
    for step in range(1, max(checkpoints) + 1):
        rows = torch.randint(len(targets), (batch,), generator=generator)
        loss = 0.5 * ((head(states[rows]).squeeze(-1) - targets[rows]) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(head.parameters(), max_grad_norm)
        optimizer.step()
        if step in checkpoints:
            copies[step] = torch.nn.Linear(states.shape[1], 1)
            copies[step].load_state_dict(head.state_dict())
    return copies


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", required=True, help="ppo_config.json of an `era train ppo` run: suite, reward, "
                    "sampling, episodes and seed come from it")
    ap.add_argument("--model", default="", help="policy and critic to probe (default: the config's model)")
    ap.add_argument("--out", required=True, help="folder for the graphs' logs and critic_probe.json")
    ap.add_argument("--rollouts", type=int, default=3, help="rollouts of the fixed policy; the first is fitted")
    ap.add_argument("--ridge", type=float, default=3.0, help="ridge penalty on standardised states")
    ap.add_argument("--lr", type=float, default=1e-3, help="AdamW rate of the gradient-fitted head")
    ap.add_argument("--steps", default="55,200,2000", help="step counts at which the gradient-fitted head is scored")
    ap.add_argument("--minibatch", type=int, default=64, help="turns per gradient step")
    args = ap.parse_args()
    cfg = PPOConfig(**json.loads(Path(args.config).read_text()))
    cfg = dataclasses.replace(cfg, model=args.model or cfg.model, out=args.out, resume=False, record=False)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    procs = init_processes()
    torch.manual_seed(cfg.seed)
    actor = HFPolicy(HFPolicyConfig(model=cfg.model, device=procs.device))
    actor.model.eval()
    critic = Critic(Path(cfg.model), device=procs.device)
    sampling = SamplingOptions(max_new_tokens=cfg.max_new_tokens, temperature=cfg.temperature, top_p=cfg.top_p)
    rollouts = []   # per rollout: (layout of each turn, state, target)
    with environments(graph_nodes(cfg), ["/probe0", "/probe1"], workdir=out / "graphs", node_name="critic_probe") as envs:
        for iteration in range(args.rollouts):
            episodes = collect(actor, envs, episode_specs(cfg, iteration, procs),
                               dataclasses.replace(sampling, seed=cfg.seed * 100_003 + iteration), cfg.turn_timeout_s)
            turns = [t for ep in episodes for t in ep.turns]
            with torch.no_grad():
                states = torch.stack([critic.states(critic.build_inputs(t.prompt))[0] for t in turns]).float()
            # What the first update regresses V(x_t) on: turn-level GAE under a zero head (V(x_{T+1}) = 0).
            targets = [g for ep in episodes
                       for g in turn_level_gae([t.reward for t in ep.turns], [0.0] * len(ep.turns), cfg.gamma, cfg.lam)]
            layouts = [ep.index for ep in episodes for _ in ep.turns]
            rollouts.append((layouts, states, torch.tensor(targets)))
            print(f"[probe] rollout {iteration}: success {sum(ep.success for ep in episodes) / len(episodes):.3f}, "
                  f"{len(turns)} turns", flush=True)
    layouts, states, targets = rollouts[0]
    means = {layout: targets[[i for i, l in enumerate(layouts) if l == layout]].mean() for layout in set(layouts)}
    critic.fit_head(states, targets, args.ridge)
    checkpoints = [int(s) for s in args.steps.split(",")]
    stepped = head_steps(states, targets, args.lr, args.minibatch, checkpoints, cfg.max_grad_norm, cfg.seed)
    result = {"config": args.config, "model": cfg.model, "fitted_turns": len(targets), "scored": []}
    with torch.no_grad():
        for k, (lay, x, y) in enumerate(rollouts[1:], start=1):
            row = {"rollout": k, "turns": len(y),
                   "layout_mean": explained(y, torch.stack([means.get(l, targets.mean()) for l in lay])),
                   f"ridge_{args.ridge:g}": explained(y, critic.head(x).squeeze(-1)),
                   **{f"adamw_{args.lr:g}_{s}_steps": explained(y, head(x).squeeze(-1)) for s, head in stepped.items()}}
            result["scored"].append(row)
            print("[probe] " + ", ".join(f"{key} {value:.3f}" if isinstance(value, float) else f"{key} {value}"
                                         for key, value in row.items()), flush=True)
    (out / "critic_probe.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
