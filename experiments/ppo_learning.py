"""Does PPO raise success over EPL alone? The learning table of issue 11, on the embedded default.

For each level and seed: collect expert demonstrations through the graph (once per level), run EPL on
their raw trajectories but stop it early (below what it could fit), evaluate that EPL-only model through
the graph on the demonstrated training episodes and on held-out evaluation episodes, run `era train ppo`
from it with two environment namespaces, and evaluate the PPO actor the same way. Every finished cell is
kept in OUT/cells/*.json and not rerun; OUT/results.md is the table, OUT/results.json the figures.

    .venv/bin/python experiments/ppo_learning.py --out runs/ppo_learning            # both levels, seeds 0 and 1
    .venv/bin/python experiments/ppo_learning.py --levels low --seeds 0 --ppo-iterations 2 --demos 2 --episodes 2 \
        --epl-steps-low 20 --out /tmp/smoke                                            # a smoke run
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def demonstrations(level: str, args, out: Path) -> tuple[Path, int]:
    """The level's demonstration bag and the agent's response limit (longest demonstrated response + 25 %)."""
    from agent_node.tiny_model import init_tiny_model
    from trainer.epl.demonstrations import collect
    from trainer.epl.datasets import build_prior, load_episodes
    from trainer.pipeline.stages import response_limit
    from trainer.epl.sample import RAW

    bag = out / f"demos_{level}"
    if not bag.exists():
        collect(level, ["base"], args.demos, "train", bag, args.image_size, namespace=f"/learn_collect_{level}",
                progress=lambda _: None)
    tokenizer_probe = init_tiny_model(out / "tokenizer_probe", size=args.size, image_size=args.image_size)
    return bag, response_limit(tokenizer_probe, {RAW: build_prior(RAW, load_episodes([bag]))})


def evaluate_both(model: str, level: str, args, max_new_tokens: int, work: Path) -> dict:
    """Success on the demonstrated training episodes and on held-out evaluation episodes; each split's
    episodes.jsonl is kept beside its logs, so EPL-only and EPL+RL can be compared layout by layout."""
    from trainer.evaluation.harness import evaluate

    out = {}
    for split, episodes in (("train", min(args.demos, args.episodes)), ("eval", args.episodes)):
        result = evaluate(model, level, ["base"], episodes, args.image_size, namespace=f"/learn_eval_{split}",
                          max_new_tokens=max_new_tokens, split=split, progress=lambda _: None,
                          workdir=work / f"eval_{split}", out=work / f"eval_{split}")
        out[split] = result["subsets"]["base"] | {"wall_s": result["wall_s"]}
    return out


def cell(level: str, seed: int, bag: Path, max_new_tokens: int, args, out: Path) -> dict:
    from agent_node.tiny_model import init_tiny_model
    from trainer.epl.datasets import build_prior, load_episodes
    from trainer.epl.config import EPLConfig
    from trainer.epl.sft import train as epl_train
    from trainer.rl.config import PPOConfig, PRESETS
    from trainer.rl.ppo import train as ppo_train
    from trainer.epl.sample import RAW

    work = out / f"{level}_seed{seed}"
    start = time.monotonic()
    model0 = init_tiny_model(work / "init", size=args.size, image_size=args.image_size, seed=seed)
    steps = args.epl_steps_low if level == "low" else args.epl_steps_high
    epl = epl_train(EPLConfig(model=str(model0), out=str(work / "epl"), curriculum=RAW, lr=args.epl_lr,
                              batch_size=16, max_steps=steps, seed=seed, save_interval=0, progress=False),
                    {RAW: build_prior(RAW, load_episodes([bag]))})
    epl_s = time.monotonic() - start
    epl_only = evaluate_both(str(work / "epl"), level, args, max_new_tokens, work / "epl_only")
    start = time.monotonic()
    rows = ppo_train(PPOConfig(**{**PRESETS["embedded"], "model": str(work / "epl"), "out": str(work / "ppo"),
                                  "suite": level, "envs": 2, "iterations": args.ppo_iterations,
                                  "episodes_per_iteration": args.ppo_episodes,
                                  "train_episodes": args.ppo_layouts or args.demos, "lam": args.lam,
                                  "temperature": args.temperature, "actor_lr": args.actor_lr, "reward": args.reward,
                                  "target_kl": args.target_kl, "norm_adv": args.norm_adv,
                                  "minibatch_turns": args.minibatch_turns, "update_epochs": args.update_epochs,
                                  "value_clip": args.value_clip, "critic_warmup": args.critic_warmup,
                                  "critic_fit": args.critic_fit, "drop_settled": args.drop_settled,
                                  "image_size": args.image_size,
                                  "max_new_tokens": max_new_tokens, "seed": seed,
                                  # a checkpoint every iteration (the default): a run stopped early leaves an actor
                                  "record": False, "progress": False}))
    ppo_s = time.monotonic() - start
    with_rl = evaluate_both(str(work / "ppo" / "checkpoint" / "actor"), level, args, max_new_tokens, work / "epl_rl")
    return {"level": level, "seed": seed, "epl": {"steps": epl.steps, "first_loss": epl.first_loss,
                                                  "final_loss": epl.final_loss, "seconds": epl_s},
            "ppo": {"iterations": len(rows), "seconds": ppo_s, "episodes": sum(r["episodes"] for r in rows),
                    "success_by_iteration": [r["success"] for r in rows],
                    "actor_steps_by_iteration": [r["actor_steps"] for r in rows],
                    "approx_kl_by_iteration": [r["approx_kl"] for r in rows],
                    "explained_variance_by_iteration": [r["explained_variance"] for r in rows]},
            "epl_only": epl_only, "epl_rl": with_rl}


def table(cells: list[dict]) -> str:
    lines = ["| level | seed | EPL steps | PPO iterations (episodes) | EPL-only demonstrated | EPL+RL demonstrated "
             "| EPL-only held-out | EPL+RL held-out | EPL s | PPO s |", "|" + "---|" * 10]
    for c in cells:
        def rate(run, split):
            r = c[run][split]
            return f"{r['success']}/{r['episodes']}"
        lines.append(f"| {c['level']} | {c['seed']} | {c['epl']['steps']} | {c['ppo']['iterations']} "
                     f"({c['ppo']['episodes']}) | {rate('epl_only', 'train')} | {rate('epl_rl', 'train')} | "
                     f"{rate('epl_only', 'eval')} | {rate('epl_rl', 'eval')} | {c['epl']['seconds']:.0f} | "
                     f"{c['ppo']['seconds']:.0f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    from trainer.rl.config import PPOConfig, PRESETS, REWARDS

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="results folder (finished cells are kept and not rerun)")
    p.add_argument("--levels", default="low,high", help="comma-separated: low, high")
    p.add_argument("--seeds", default="0,1", help="comma-separated seeds (model init, data order, sampling)")
    p.add_argument("--demos", type=int, default=10, help="expert demonstrations per level (training episodes 0..N-1)")
    p.add_argument("--episodes", type=int, default=10, help="evaluation episodes per split")
    p.add_argument("--epl-steps-low", type=int, default=300, help="low-level EPL steps: stopped early, below what "
                   "it could fit (the calibration is in docs/lab/ppo-learning.md, \"Where to stop EPL\")")
    p.add_argument("--epl-steps-high", type=int, default=300, help="high-level EPL steps, likewise")
    p.add_argument("--epl-lr", type=float, default=3e-3, help="EPL peak learning rate")
    p.add_argument("--ppo-iterations", type=int, default=15, help="PPO iterations (the paper's high-level count)")
    p.add_argument("--ppo-episodes", type=int, default=8, help="episodes per PPO iteration, over the 2 namespaces; "
                   "the iterations cycle through the demonstrated training episodes")
    p.add_argument("--ppo-layouts", type=int, default=0, help="PPO trains on demonstrated episodes 0..N-1 "
                   "(0 = all of them); fewer layouts at the same rollout batch give more samples of each")
    p.add_argument("--temperature", type=float, default=1.0, help="PPO rollout sampling temperature")
    p.add_argument("--actor-lr", type=float, default=PRESETS["embedded"]["actor_lr"],
                   help="PPO actor learning rate (the embedded preset's by default)")
    p.add_argument("--target-kl", type=float, default=0.0, help="PPO: stop an iteration's actor steps once a "
                   "mini-batch's approximate KL to the rollout policy passes this (0 = off)")
    p.add_argument("--lam", type=float, default=PPOConfig.lam, help="PPO: GAE lambda (the paper's by default); "
                   "lower grades a turn more by its own reward and the next value, less by the rest of its episode")
    p.add_argument("--norm-adv", action="store_true", help="PPO: whiten the advantages of each iteration")
    p.add_argument("--minibatch-turns", type=int, default=PPOConfig.minibatch_turns,
                   help="PPO: turns per mini-batch step (the paper's by default)")
    p.add_argument("--update-epochs", type=int, default=PPOConfig.update_epochs,
                   help="PPO: passes over each rollout (the paper's by default)")
    p.add_argument("--value-clip", type=float, default=PPOConfig.value_clip,
                   help="PPO: value-loss clip range around the rollout's values, 0 = off (the paper's by default)")
    p.add_argument("--critic-warmup", type=int, default=PPOConfig.critic_warmup,
                   help="PPO: critic-only passes over the first rollout (the paper's by default)")
    p.add_argument("--critic-fit", type=float, default=PPOConfig.critic_fit,
                   help="PPO: set the value head to a ridge least-squares fit of the first rollout's targets with "
                   "this penalty before the warm-up (0 = off, the paper's)")
    p.add_argument("--drop-settled", action="store_true", help="PPO: update only on the layouts whose episodes "
                   "in the rollout ended differently (DAPO's dynamic sampling filter)")
    p.add_argument("--reward", default="all", choices=sorted(REWARDS), help="PPO reward components (outcome = "
                   "success only)")
    p.add_argument("--size", default="xs", help="tiny model size")
    p.add_argument("--image-size", type=int, default=112, help="camera and model image side")
    args = p.parse_args()
    out = Path(args.out)
    (out / "cells").mkdir(parents=True, exist_ok=True)
    cells = []
    for level in args.levels.split(","):
        bag, max_new_tokens = demonstrations(level, args, out)
        for seed in (int(s) for s in args.seeds.split(",")):
            path = out / "cells" / f"{level}_seed{seed}.json"
            if not path.exists():
                print(f"[learning] {level} seed {seed} ...", flush=True)
                path.write_text(json.dumps(cell(level, seed, bag, max_new_tokens, args, out), indent=2) + "\n")
            cells.append(json.loads(path.read_text()))
            (out / "results.md").write_text(table(cells))
            print(table(cells), flush=True)
    (out / "results.json").write_text(json.dumps({"args": vars(args), "cells": cells}, indent=2) + "\n")


if __name__ == "__main__":
    main()
