"""How close is `era plan`'s activation formula to what autograd really saves? One EPL step of one sample per
tiny folder (qwen2_5_vl, idefics3, llava), the bytes of the distinct storages saved for the backward against
`trainer.run.memory_plan.model_bytes`. The test asserts 0.8-1.2 on two folders; this prints all four.

    PYTHONPATH=. .venv/bin/python experiments/memory_plan_check.py
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from agent_node.tiny_model import init_tiny_model
from tests.trainer.run.test_memory_plan import saved_bytes_of_one_step
from trainer.run.memory_plan import PlanConfig, count_parameters, model_bytes

CASES = [("qwen2_5_vl", "xs", "high"), ("qwen2_5_vl", "s", "low"), ("idefics3", "s", "low"), ("llava", "xs", "high")]


def main() -> None:
    print(f"{'family':<11} {'size':<4} {'level':<5} {'tokens':>6} {'scored':>6} {'planned':>12} {'measured':>12} ratio")
    for family, size, level in CASES:
        model = init_tiny_model(Path(tempfile.mkdtemp()) / "m", size=size, image_size=112, family=family)
        measured, tokens, scored, _ = saved_bytes_of_one_step(model, level, 112)
        planned = model_bytes(count_parameters(str(model)), PlanConfig(model=str(model), micro_batch_size=1,
                              seq_length=tokens, response_tokens=scored), "ddp")["activations"]
        print(f"{family:<11} {size:<4} {level:<5} {tokens:>6} {scored:>6} {planned:>12,} {measured['activations']:>12,} "
              f"{planned / measured['activations']:.3f}", flush=True)


if __name__ == "__main__":
    main()
