"""Does a model's answer depend on its camera image? Image questions from scene bags, and a greedy probe.

The low-level first turn names the objects in view ("a gray star at [44, 30, 16]"), so the image has to
reach the answer. These questions check that on their own, without the rest of an episode:

- `colour BAGS... -o OUT`: for every scene of BAGS (`era collect --resets-only` bags), "What colour is the
  TYPE?" for each object whose type is unique in the scene; the answer is its colour word. The model has
  to find the object by its shape among the image tokens, a content lookup with no order to work out.
- `windows BAGS... -o OUT [--side W]`: a window of W pixels cut around each object (its centre projected
  into the image with the simulator's camera), "What is the object in the middle?" -> its type. The
  object is large here, so this asks for its shape without the search.
- `place BAGS... -o OUT`: on the whole scene, "What object is located at [X, Y, Z]?" for each object with
  coordinates of its own; the answer is its type. The first low-level turn needs exactly this: the
  coordinates come from `additional_info`, the shape only from the image, at a place the question names.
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
from sim_node.low_level.scene import SceneConfig, camera_matrices
from trainer.datasets import load_episodes
from trainer.priors.env_anchored import grid_text
from trainer.sample import RAW, Sample, read_samples, write_samples


def first_scenes(bags: list[str]):
    """(episode, step, image, objects left to right) of each episode's first observed scene."""
    for ep in load_episodes(bags):
        steps = [s for s in sorted(ep.observations) if ep.states.get(s) and ep.states[s].objects_left_to_right]
        if steps:
            first = steps[0]
            yield ep, first, ep.observations[first].image, left_to_right(ep.states[first].objects_left_to_right)


def colour_questions(bags: list[str]) -> list[Sample]:
    out = []
    for ep, step, image, objects in first_scenes(bags):
        types = Counter(o.type for o in objects)
        out += [Sample(prior=RAW, system="", user=f"What colour is the {o.type}?", image=image, response=o.color,
                       subtype="colour", level="low", episode_id=ep.episode_id, step=step)
                for o in objects if types[o.type] == 1]
    return out


def place_questions(bags: list[str]) -> list[Sample]:
    out = []
    for ep, step, image, objects in first_scenes(bags):
        grids = Counter(grid_text(o) for o in objects)
        out += [Sample(prior=RAW, system="", user=f"What object is located at {grid_text(o)}?", image=image,
                       response=o.type, subtype="place", level="low", episode_id=ep.episode_id, step=step)
                for o in objects if grids[grid_text(o)] == 1]
    return out


def pixel(position, side: int) -> tuple[int, int]:
    """Where a world point lands in a square camera image of the low-level scene."""
    view, proj = (np.asarray(m).reshape(4, 4).T for m in camera_matrices(SceneConfig()))
    x, y, _, w = proj @ view @ np.array([*position, 1.0])
    return int(round((x / w + 1) / 2 * side)), int(round((1 - y / w) / 2 * side))


def object_windows(bags: list[str], side: int) -> list[Sample]:
    out, half = [], side // 2
    for ep, step, image, objects in first_scenes(bags):
        padded = np.pad(image, ((half, half), (half, half), (0, 0)), mode="edge")
        for o in objects:
            x, y = pixel(o.position, image.shape[0])
            out.append(Sample(prior=RAW, system="", user="What is the object in the middle?",
                              image=np.ascontiguousarray(padded[y:y + side, x:x + side]), response=o.type,
                              subtype="object_type", level="low", episode_id=ep.episode_id, step=step))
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
    q = sub.add_parser("place", help="object-at-coordinates questions from scene bags")
    q.add_argument("bags", nargs="+")
    q.add_argument("-o", "--out", required=True)
    w = sub.add_parser("windows", help="object windows from scene bags")
    w.add_argument("bags", nargs="+")
    w.add_argument("-o", "--out", required=True)
    w.add_argument("--side", type=int, default=64, help="window side in image pixels")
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
    if args.command == "colour":
        data = colour_questions(args.bags)
    elif args.command == "place":
        data = place_questions(args.bags)
    elif args.command == "windows":
        data = object_windows(args.bags, args.side)
    else:
        data = solid_colours(args.samples, args.seed)
    print(f"{write_samples(args.out, {RAW: data})} samples -> {args.out}")


if __name__ == "__main__":
    main()
