"""`era plan`: what EPL and PPO need per GPU before a run starts (trainer/run/memory_plan.py): a table per
stage with the weights, gradients, optimizer state and activations of the actor and the critic, the
reference model and the rollout's KV cache, under DDP and, on several GPUs, FSDP, and whether each fits.

    era plan --shape qwen2.5-vl-3b --gpus 2              # the paper's model on two GPUs
    era plan --shape qwen2.5-vl-3b --gpus 1 --lora-rank 16
    era plan --model runs/epl_high --seq-length 3000 --json

The CUDA context and allocator slack (1-2 GiB a GPU) are not in the figures.
"""
from __future__ import annotations

from era_ros.errors import InputError
from era_ros.report import add_report_command, report


def run(args) -> int:
    from trainer.run.config import config_from_args
    from trainer.run.memory_plan import PlanConfig, plan, rows

    cfg = config_from_args(PlanConfig, args)
    try:
        result = plan(cfg)
    except (OSError, ValueError) as exc:
        raise InputError(str(exc)) from exc
    c = result["counts"]
    what = cfg.model or f"{cfg.shape} (full depth)"
    lora = f", LoRA rank {cfg.lora_rank} ({c['trainable_lora']:,} adapter parameters)" if cfg.lora_rank else ""
    print(f"{what}: {c['total']:,} parameters ({c['vision']:,} in the frozen vision encoder){lora}; "
          f"{cfg.gpus} x {cfg.gpu_memory_gib:g} GiB, micro-batch {cfg.micro_batch_size} x {cfg.seq_length} tokens, "
          f"{cfg.response_tokens} scored, rollout batch {cfg.rollout_batch}")
    for stage in ("epl", "ppo"):
        headers, table = rows(result, stage)
        report("", headers, table, result, args.json and stage == "ppo")
    return 0


def register(subparsers) -> None:
    from trainer.run.config import add_config_flags
    from trainer.run.memory_plan import PlanConfig

    p = add_report_command(subparsers, "plan", run, "memory per GPU of EPL and PPO under DDP, FSDP and LoRA, and "
                           "what fits", __doc__, "counts{total, vision, projector, layers, trainable_lora}, "
                           "epl / ppo{strategy: {parts{name: bytes}, total, fits}}.")
    add_config_flags(p, PlanConfig, required=())   # a folder or a shape: run() checks that one is given
