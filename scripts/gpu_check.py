"""The 3B-shaped model through the three phases a GPU user runs, each timed and its peak memory measured:
EPL steps (bf16 autocast over float32 weights, as `era train epl` trains), a rollout batch (generation in
bf16) and PPO updates of a bf16 actor and critic. Run by scripts/gpu_check.sh; prints a table and, last, one
JSON line. On a CPU it runs too, small (2 layers), as the check of the script itself.

    .venv/bin/python scripts/gpu_check.py [--layers 36] [--device cuda] [--epl-steps 3] [--rollout-batch 8]
"""
from __future__ import annotations

import argparse
import json
import random
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import torch


def peak_bytes(device: str) -> int:
    """The phase's peak: CUDA's allocator high-water mark (reset per phase), or on a CPU this process's peak
    RSS so far (the kernel keeps one high-water mark a process)."""
    if device.startswith("cuda"):
        return torch.cuda.max_memory_allocated(device)
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def reset_peak(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize(device)
        torch.cuda.reset_peak_memory_stats(device)


def prompts(n: int, image_size: int, seed: int = 0):
    from agent_node.policy import Prompt
    from agent_node.tiny_model import sample_dialogue

    rng, pixels = random.Random(seed), np.random.default_rng(seed)
    out = []
    for _ in range(n):
        system, user, response = sample_dialogue(rng, "low")
        out.append((Prompt(system, user, pixels.integers(0, 256, (image_size, image_size, 3), dtype=np.uint8)),
                    response))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    p.add_argument("--layers", type=int, default=0, help="text and vision layers (0: 36 on a GPU, 2 on a CPU)")
    p.add_argument("--image-size", type=int, default=224)
    p.add_argument("--epl-steps", type=int, default=3)
    p.add_argument("--batch-size", type=int, default=4, help="EPL samples per step (micro-batches of 1)")
    p.add_argument("--rollout-batch", type=int, default=8)
    p.add_argument("--new-tokens", type=int, default=64)
    p.add_argument("--ppo-updates", type=int, default=2)
    p.add_argument("--work", default="", help="folder for the model and the runs (default: a temporary one)")
    args = p.parse_args()
    from era_ros.offline import stay_offline

    stay_offline()   # nothing is downloaded: the model is built here
    layers = args.layers or (36 if args.device.startswith("cuda") else 2)
    work = Path(args.work or tempfile.mkdtemp(prefix="gpu_check_"))

    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.policy import SamplingOptions
    from agent_node.shaped_model import init_shaped_model
    from trainer.epl.config import EPLConfig
    from trainer.epl.sample import RAW, Sample
    from trainer.epl.sft import train
    from trainer.rl.config import PPOConfig
    from trainer.rl.critic import Critic
    from trainer.rl.ppo import update
    from trainer.rl.rollout import EpisodeRecord, TurnRecord
    from trainer.run.processes import Processes

    rows = []
    start = time.perf_counter()
    model = init_shaped_model(work / "model", layers=layers, image_size=args.image_size)
    rows.append({"phase": "build", "seconds": time.perf_counter() - start, "peak_gib": None, "rate": ""})

    # EPL: the trainer as `era train epl` runs it.
    samples = [Sample(RAW, q.system, q.user, q.image, r, level="low", episode_id="e", step=i)
               for i, (q, r) in enumerate(prompts(args.batch_size, args.image_size))]
    reset_peak(args.device)
    result = train(EPLConfig(model=str(model), out=str(work / "epl"), curriculum="raw", batch_size=args.batch_size,
                             micro_batch_size=1, max_steps=args.epl_steps, save_interval=0, lr=1e-5, progress=False,
                             device=args.device), {RAW: samples})
    rows.append({"phase": f"EPL, {result.steps} steps of {args.batch_size}", "seconds": result.seconds,
                 "peak_gib": peak_bytes(args.device) / 2 ** 30, "rate": f"{result.samples_per_second:.2f} samples/s"})

    # A rollout batch: one batched generate call, as the trainer plays --envs namespaces.
    actor = HFPolicy(HFPolicyConfig(model=str(model), device=args.device, dtype="bfloat16"))
    batch = [q for q, _ in prompts(args.rollout_batch, args.image_size, seed=1)]
    reset_peak(args.device)
    begin = time.perf_counter()
    generations = actor.generate_batch(batch, SamplingOptions(max_new_tokens=args.new_tokens, temperature=1.0,
                                                              seed=0))
    seconds = time.perf_counter() - begin
    tokens = sum(len(g.token_ids) for g in generations)
    rows.append({"phase": f"rollout, batch {args.rollout_batch}", "seconds": seconds,
                 "peak_gib": peak_bytes(args.device) / 2 ** 30, "rate": f"{tokens / seconds:.1f} tokens/s"})

    # PPO updates of a bf16 actor and critic on that batch, as one episode of rewarded turns.
    critic = Critic(model, device=args.device, dtype="bfloat16")
    turns = [TurnRecord(q, g.token_ids, g.logprobs, g.text, True, reward=float(i % 2))
             for i, (q, g) in enumerate(zip(batch, generations))]
    episode = EpisodeRecord("/check0", "e0", "base", 0, "train", 0, success=True, turns=turns)
    actor_opt = torch.optim.AdamW([q for q in actor.model.parameters() if q.requires_grad], lr=1e-6)
    critic_opt = torch.optim.AdamW([q for q in critic.parameters() if q.requires_grad], lr=1e-5)
    cfg = PPOConfig(minibatch_turns=len(turns), critic_warmup=0, temperature=1.0)
    procs = Processes(0, 1, args.device, args.device.startswith("cuda"))
    reset_peak(args.device)
    begin = time.perf_counter()
    for iteration in range(args.ppo_updates):
        update(iteration + 1, [episode], actor, critic, None, actor_opt, critic_opt, cfg, random.Random(0), procs)
    seconds = time.perf_counter() - begin
    rows.append({"phase": f"PPO, {args.ppo_updates} updates of {len(turns)} turns", "seconds": seconds,
                 "peak_gib": peak_bytes(args.device) / 2 ** 30,
                 "rate": f"{args.ppo_updates * len(turns) / seconds:.2f} turns/s"})

    card = torch.cuda.get_device_name(args.device) if args.device.startswith("cuda") else "cpu"
    print(f"gpu_check: Qwen2.5-VL-3B shape, {layers} layers, on {card} ({'allocator peak' if card != 'cpu' else 'peak RSS'})")
    print(f"{'phase':<34} {'seconds':>8} {'peak GiB':>9}  rate")
    for r in rows:
        peak = "" if r["peak_gib"] is None else f"{r['peak_gib']:.2f}"
        print(f"{r['phase']:<34} {r['seconds']:>8.1f} {peak:>9}  {r['rate']}")
    print(json.dumps({"device": card, "layers": layers, "phases": rows}))


if __name__ == "__main__":
    main()
