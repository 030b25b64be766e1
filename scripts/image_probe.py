"""Does a model's answer depend on its camera image? Two image questions and a greedy probe.

The low-level first turn names the objects in view ("a gray star at [44, 30, 16]"), so the image has to
reach the answer. These questions check that on their own, without the rest of an episode:

- `colour BAGS... -o OUT`: for every scene of BAGS (`era collect --resets-only` bags), "What colour is the
  TYPE?" for each object whose type is unique in the scene; the answer is its colour word. The model has
  to find the object by its shape among the image tokens, a content lookup with no order to work out.
- `solid -o OUT [--samples N] [--seed S]`: an image of one solid colour (one of the scenes' 19, with a
  little pixel noise), "What colour is the image?". No search at all: if this is not learnt, no image
  reaches the answer.
- `probe MODEL SAMPLES`: greedy answers to every sample of a sample file; exact matches, and the answers
  given most often (a model that answers the same word for every image ignores it).

The sample files train with `era train epl --data OUT --curriculum raw --no-freeze-vision`.

    .venv/bin/python scripts/image_probe.py colour runs/scenes -o colour.jsonl
    .venv/bin/python scripts/image_probe.py probe MODEL colour_eval.jsonl
"""
from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from era_ros.agent_framework.visual_description import COLOR_RGB, left_to_right
from trainer.datasets import load_episodes
from trainer.sample import RAW, Sample, read_samples, write_samples


def colour_questions(bags: list[str]) -> list[Sample]:
    out = []
    for ep in load_episodes(bags):
        steps = [s for s in sorted(ep.observations) if ep.states.get(s) and ep.states[s].objects_left_to_right]
        if not steps:
            continue
        objects = left_to_right(ep.states[steps[0]].objects_left_to_right)
        types = Counter(o.type for o in objects)
        out += [Sample(prior=RAW, system="", user=f"What colour is the {o.type}?", image=ep.observations[steps[0]].image,
                       response=o.color, subtype="colour", level="low", episode_id=ep.episode_id, step=steps[0])
                for o in objects if types[o.type] == 1]
    return out


def solid_colours(samples: int, seed: int, side: int = 112) -> list[Sample]:
    rng = np.random.default_rng(seed)
    names = list(COLOR_RGB)
    out = []
    for _ in range(samples):
        name = names[rng.integers(len(names))]
        rgb = np.asarray(COLOR_RGB[name], dtype=float) * 255
        image = np.clip(rgb + rng.normal(0, 8, (side, side, 3)), 0, 255).astype(np.uint8)
        out.append(Sample(prior=RAW, system="", user="What colour is the image?", image=image, response=name,
                          subtype="solid_colour", level="low"))
    return out


def probe(model: str, path: str) -> None:
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.policy import Prompt, SamplingOptions

    policy = HFPolicy(HFPolicyConfig(model=model, device="cpu"))
    samples = [s for group in read_samples(path).values() for s in group]
    answers, right = Counter(), 0
    for s in samples:
        got = policy.generate(Prompt(s.system, s.user, s.image), SamplingOptions(max_new_tokens=16)).text.strip()
        right += got == s.response
        answers[got] += 1
    commonest = Counter(s.response for s in samples).most_common(1)[0][1]
    print(f"{model}: {right}/{len(samples)} exact (always the commonest answer: {commonest}); "
          f"{len(answers)} distinct answers, the commonest {dict(answers.most_common(3))}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("colour", help="colour questions from scene bags")
    c.add_argument("bags", nargs="+")
    c.add_argument("-o", "--out", required=True)
    s = sub.add_parser("solid", help="solid-colour images")
    s.add_argument("-o", "--out", required=True)
    s.add_argument("--samples", type=int, default=4000)
    s.add_argument("--seed", type=int, default=0)
    r = sub.add_parser("probe", help="greedy answers of a model to a sample file")
    r.add_argument("model")
    r.add_argument("samples")
    args = p.parse_args()
    if args.command == "probe":
        probe(args.model, args.samples)
        return
    data = colour_questions(args.bags) if args.command == "colour" else solid_colours(args.samples, args.seed)
    print(f"{write_samples(args.out, {RAW: data})} samples -> {args.out}")


if __name__ == "__main__":
    main()
