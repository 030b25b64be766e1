"""`era bench model`: what a model costs on this machine, side by side in one run: seconds per EPL training
sample (forward and backward of one synthetic turn of each level, in float32 and, where the hardware computes
in bf16, under bf16 autocast) and seconds per generated turn (a fixed number of sampled tokens).

The default pair is the embedded models: the tiny random xs and the pretrained SmolLM2 default (built under
ERA_HOME on first use). The figures depend on the CPU: name it beside them (`lscpu`), since bf16 on a CPU
without bf16 instructions is many times slower than float32.
"""
from __future__ import annotations

import random
import statistics
import time

from era_ros.report import add_report_command, at_least, report

JSON_KEYS = "cpu, native_bf16, threads, models[{model, params, family, rows{level: {prompt_tokens, train_fp32_s, " \
            "train_bf16_s, generate_s, new_tokens}}}]."


def timed(fn, repeat: int) -> float:
    """The median of ``repeat`` runs after one warm-up (allocator, kernels)."""
    fn()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def measure(model: str, levels, new_tokens: int, repeat: int, bf16: bool) -> dict:
    import numpy as np
    import torch
    import torch.nn.functional as F

    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.policy import Prompt, SamplingOptions
    from agent_node.tiny_model import sample_dialogue
    from trainer.epl.sample import RAW, Sample
    from trainer.epl.sft import IGNORE_INDEX, collate, encode_sample

    policy = HFPolicy(HFPolicyConfig(model=model, device="cpu"))
    rows = {}
    for level in levels:
        system, user, response = sample_dialogue(random.Random(0), level)
        image = np.random.default_rng(0).integers(0, 256, (112, 112, 3), dtype=np.uint8)
        batch = collate([encode_sample(policy, Sample(RAW, system, user, image, response, level=level), 8192)],
                        policy.tokenizer.pad_token_id)
        labels = batch.pop("labels")

        def step(autocast: bool) -> None:
            policy.model.train()
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
                logits = policy.model(**batch).logits
                loss = F.cross_entropy(logits[:, :-1].flatten(0, 1).float(), labels[:, 1:].flatten(),
                                       ignore_index=IGNORE_INDEX)
            loss.backward()
            policy.model.zero_grad(set_to_none=True)

        options = SamplingOptions(max_new_tokens=new_tokens, temperature=1.0, seed=0)
        prompt = Prompt(system, user, image)
        generated = policy.generate(prompt, options)
        rows[level] = {"prompt_tokens": generated.prompt_tokens, "train_fp32_s": timed(lambda: step(False), repeat),
                       "train_bf16_s": timed(lambda: step(True), repeat) if bf16 else None,
                       "generate_s": timed(lambda: policy.generate(prompt, options), repeat),
                       "new_tokens": len(generated.token_ids)}
    return {"model": model, "family": policy.family.name, "params": sum(p.numel() for p in policy.model.parameters()),
            "rows": rows}


def run(args) -> int:
    import platform

    import torch
    from transformers.utils.logging import disable_progress_bar

    from agent_node.default_model import default_model_dir, pretrained_model_dir
    from trainer.run.processes import cpu_info, native_bf16

    disable_progress_bar()
    torch.set_num_threads(args.threads)
    bf16 = native_bf16("cpu")
    models = args.model or [str(default_model_dir("xs")), str(pretrained_model_dir())]
    cpu = cpu_info("model name") or platform.processor()
    results = [measure(m, args.levels, args.new_tokens, args.repeat, bf16) for m in models]
    rows = [[r["model"], level, r["params"], v["prompt_tokens"], v["train_fp32_s"],
             "n/a" if v["train_bf16_s"] is None else v["train_bf16_s"], v["generate_s"], v["new_tokens"]]
            for r in results for level, v in r["rows"].items()]
    data = {"cpu": cpu, "native_bf16": bf16, "threads": args.threads, "models": results}
    report(f"Model costs on {cpu} ({args.threads} threads, bf16 instructions: {'yes' if bf16 else 'no'}): seconds "
           f"per training sample (forward + backward) and per generated turn", ["model", "level", "params", "prompt tok",
           "train fp32 s", "train bf16 s", "generate s", "new tok"], rows, data, args.json)
    return 0


def register(subparsers) -> None:
    p = add_report_command(subparsers, "model", run, "seconds per training sample and per generated turn, models "
                           "side by side", __doc__, JSON_KEYS)
    p.add_argument("--model", action="append", help="model folder (repeat to compare; default: the embedded xs "
                   "and the pretrained SmolLM2 default)")
    p.add_argument("--levels", nargs="+", choices=("low", "high"), default=["low", "high"])
    p.add_argument("--new-tokens", type=at_least(1), default=64, help="sampled tokens per generated turn")
    p.add_argument("--repeat", type=at_least(1), default=2, help="timed runs of each figure (median)")
    p.add_argument("--threads", type=at_least(1), default=2, help="torch CPU threads")
