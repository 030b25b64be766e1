"""Does a model's answer depend on its camera image? Image questions from scene bags, and a greedy probe.

The low-level first turn names the objects in view ("a gray star at [44, 30, 16]"), so the image has to
reach the answer. These questions check that on their own, without the rest of an episode:

- `colour BAGS... -o OUT`: for every scene of BAGS (`era collect --resets-only` bags), "What colour is the
  TYPE?" for each object whose type is unique in the scene; the answer is its colour word. The model has
  to find the object by its shape among the image tokens, a content lookup with no order to work out.
- `windows BAGS... -o OUT [--side W]`: a window of W pixels cut around each object (its centre projected
  into the image with the simulator's camera), "What is the object in the middle?" -> its type. The
  object is large here, so this asks for its shape without the search.
- `search BAGS... -o OUT [--side W] [--seed S]`: the colour question of `colour` on a window of W pixels
  that holds the object at a random place (the window stays inside the image, so W = the image side is
  `colour` itself). Growing W from a window that holds one or two objects to the whole scene teaches the
  search a few patches at a time.
- `place BAGS... -o OUT`: on the whole scene, "What object is located at [X, Y, Z]?" for each object with
  coordinates of its own; the answer is its type. The first low-level turn needs exactly this: the
  coordinates come from `additional_info`, the shape only from the image, at a place the question names.
  With `--colour` the answer is colour and type ("purple cube"): the colour cannot be guessed from the place.
- `describe BAGS... -o OUT`: the whole scene and its `additional_info` object list, "Describe the objects
  from left to right." -> the first low-level turn's visual description ("From left to right, I can see a
  maroon moon at [62, 27, 16], ..."). The coordinates are given; colour and shape of each entry come only
  from the image, found at the place of the entry.
- `where BAGS... -o OUT`: the whole scene and its `additional_info` object list, "Where is the TYPE?" for
  each object whose type is unique in the scene -> its entry's coordinates. What the first turn's plan
  needs: the instructed object found by its shape, then the entry at its place. With `--entry` the answer
  is the entry's name ("object 3"), so nothing has to be copied out of the list.
- `solid -o OUT [--samples N] [--seed S]`: an image of one solid colour (one of the scenes' 19, with a
  little pixel noise), "What colour is the image?". No search at all: if this is not learnt, no image
  reaches the answer.
- `probe MODEL SAMPLES [--other-image]`: greedy answers to every sample of a sample file; exact matches,
  the answers given most often (a model that answers the same word for every image ignores it) and, for
  descriptions, the share of objects whose colour and type are right at their place (the reward's q_t).
  `--other-image` gives each question the image of the sample half the file away (another scene): what
  is still right then came from the text alone.

The sample files train with `era train epl --data OUT --curriculum raw --no-freeze-vision`.

    .venv/bin/python experiments/image_probe.py colour runs/scenes -o colour.jsonl
    .venv/bin/python experiments/image_probe.py probe MODEL colour_eval.jsonl
"""
from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from era_ros.agent_framework.prompts import additional_info
from era_ros.agent_framework.visual_description import (COLOR_RGB, describe, label, left_to_right,
                                                         parse_visual_description)
from sim_node.low_level.scene import SceneConfig, camera_matrices
from trainer.epl.datasets import load_episodes
from trainer.epl.priors.env_anchored import grid_text
from trainer.epl.sample import RAW, Sample, read_samples, write_samples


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


def place_questions(bags: list[str], colour: bool = False) -> list[Sample]:
    out = []
    for ep, step, image, objects in first_scenes(bags):
        grids = Counter(grid_text(o) for o in objects)
        out += [Sample(prior=RAW, system="", user=f"What object is located at {grid_text(o)}?", image=image,
                       response=label(o) if colour else o.type, subtype="place", level="low",
                       episode_id=ep.episode_id, step=step)
                for o in objects if grids[grid_text(o)] == 1]
    return out


def describe_questions(bags: list[str]) -> list[Sample]:
    return [Sample(prior=RAW, system="", user=f"additional_info: {additional_info(objects)}\nDescribe the objects from "
                   "left to right.", image=image, response=describe(objects), subtype="describe", level="low",
                   episode_id=ep.episode_id, step=step)
            for ep, step, image, objects in first_scenes(bags)]


def where_questions(bags: list[str], entry: bool = False) -> list[Sample]:
    out = []
    for ep, step, image, objects in first_scenes(bags):
        types = Counter(o.type for o in objects)
        info = additional_info(objects)
        out += [Sample(prior=RAW, system="", user=f"additional_info: {info}\nWhere is the {o.type}?", image=image,
                       response=f"object {number}" if entry else grid_text(o), subtype="where", level="low",
                       episode_id=ep.episode_id, step=step)
                for number, o in enumerate(objects, start=1) if types[o.type] == 1]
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


def search_windows(bags: list[str], side: int, seed: int) -> list[Sample]:
    rng = np.random.default_rng(seed)
    out = []
    for ep, step, image, objects in first_scenes(bags):
        types, limit = Counter(o.type for o in objects), image.shape[0] - side
        for o in objects:
            if types[o.type] != 1:
                continue
            x, y = pixel(o.position, image.shape[0])
            left = int(np.clip(x - rng.integers(side // 8, side - side // 8 + 1), 0, limit))
            top = int(np.clip(y - rng.integers(side // 8, side - side // 8 + 1), 0, limit))
            out.append(Sample(prior=RAW, system="", user=f"What colour is the {o.type}?",
                              image=np.ascontiguousarray(image[top:top + side, left:left + side]), response=o.color,
                              subtype="colour", level="low", episode_id=ep.episode_id, step=step))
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


def objects_right(got: str, want: str) -> tuple[int, int]:
    """(objects whose colour and type are right at their place, objects in the wanted description)."""
    truth = parse_visual_description(want)
    return sum(p == t for p, t in zip(parse_visual_description(got), truth)), len(truth)


def probe(model: str, path: str, other_image: bool = False) -> None:
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.policy import Prompt, SamplingOptions

    policy = HFPolicy(HFPolicyConfig(model=model, device="cpu"))
    samples = [s for group in read_samples(path).values() for s in group]
    answers, right, objects, seen = Counter(), 0, 0, 0
    for i, s in enumerate(samples):
        image = samples[(i + len(samples) // 2) % len(samples)].image if other_image else s.image
        got = policy.generate(Prompt(s.system, s.user, image), SamplingOptions(max_new_tokens=200)).text.strip()
        right += got == s.response
        answers[got] += 1
        if s.subtype == "describe":
            hits, count = objects_right(got, s.response)
            objects, seen = objects + hits, seen + count
    commonest = Counter(s.response for s in samples).most_common(1)[0][1]
    print(f"{model}: {right}/{len(samples)} exact (always the commonest answer: {commonest}); "
          f"{len(answers)} distinct answers, the commonest {dict(answers.most_common(3))}"
          + (f"; objects right at their place: {objects}/{seen}" if seen else ""))


def scene_parser(sub, name: str, help_text: str) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=help_text)
    parser.add_argument("bags", nargs="+", help="`era collect --resets-only` bags")
    parser.add_argument("-o", "--out", required=True, help="sample file to write")
    return parser


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    scene_parser(sub, "colour", "colour questions from scene bags")
    scene_parser(sub, "place", "object-at-coordinates questions from scene bags").add_argument(
        "--colour", action="store_true", help="answer colour and type ('purple cube'), not the type alone")
    scene_parser(sub, "windows", "object windows from scene bags").add_argument(
        "--side", type=int, default=64, help="window side in image pixels")
    f = scene_parser(sub, "search", "colour questions on random windows holding the object")
    f.add_argument("--side", type=int, default=64, help="window side in image pixels")
    f.add_argument("--seed", type=int, default=0, help="seed of the window placement")
    scene_parser(sub, "where", "object-coordinates questions with the object list, from scene bags").add_argument(
        "--entry", action="store_true", help="answer the entry's name ('object 3'), not its coordinates")
    scene_parser(sub, "describe", "first-turn visual descriptions from scene bags")
    s = sub.add_parser("solid", help="solid-colour images")
    s.add_argument("-o", "--out", required=True)
    s.add_argument("--samples", type=int, default=4000)
    s.add_argument("--seed", type=int, default=0)
    r = sub.add_parser("probe", help="greedy answers of a model to a sample file")
    r.add_argument("model")
    r.add_argument("samples")
    r.add_argument("--other-image", action="store_true", help="ask each question with another scene's image")
    args = p.parse_args()
    if args.command == "probe":
        probe(args.model, args.samples, args.other_image)
        return
    if args.command == "colour":
        data = colour_questions(args.bags)
    elif args.command == "place":
        data = place_questions(args.bags, args.colour)
    elif args.command == "windows":
        data = object_windows(args.bags, args.side)
    elif args.command == "where":
        data = where_questions(args.bags, args.entry)
    elif args.command == "describe":
        data = describe_questions(args.bags)
    elif args.command == "search":
        data = search_windows(args.bags, args.side, args.seed)
    else:
        data = solid_colours(args.samples, args.seed)
    print(f"{write_samples(args.out, {RAW: data})} samples -> {args.out}")


if __name__ == "__main__":
    main()
