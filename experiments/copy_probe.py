"""Can a model copy from its prompt? Greedy answers to fresh reading samples, kind by kind.

The samples come from trainer.epl.reading with a corpus seed no training run uses (99), so every answer is a
copy the model has not seen. An answer counts as exact when it equals the expected response; for the
kinds that repeat a line (`line`, `sentence`) the words in the right place are counted too, which shows
a model that knows which words belong to the line but not their order.

    .venv/bin/python experiments/copy_probe.py MODEL [MODEL ...] [--kinds line,sentence] [--per-kind 24]
"""
from __future__ import annotations

import argparse

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import Prompt, SamplingOptions
from trainer.epl.reading import KINDS, reading_samples

SEED = 99


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("models", nargs="+", help="model folders")
    p.add_argument("--kinds", default=",".join(KINDS), help="comma-separated reading kinds to probe")
    p.add_argument("--per-kind", type=int, default=24, help="samples per kind")
    args = p.parse_args()
    kinds = args.kinds.split(",")
    samples = {kind: reading_samples(args.per_kind, SEED, (kind,)) for kind in kinds}
    for model in args.models:
        policy = HFPolicy(HFPolicyConfig(model=model, device="cpu"))
        cells = []
        for kind in kinds:
            exact = placed = words = 0
            for s in samples[kind]:
                answer = policy.generate(Prompt("", s.user, None), SamplingOptions(max_new_tokens=48)).text.strip()
                exact += answer == s.response
                expected = s.response.split()
                placed += sum(a == b for a, b in zip(answer.split(), expected))
                words += len(expected)
            in_place = f", {placed}/{words} words in place" if kind in ("line", "sentence") else ""
            cells.append(f"{kind} {exact}/{len(samples[kind])} exact{in_place}")
        print(f"{model}: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
