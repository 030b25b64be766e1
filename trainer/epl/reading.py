"""Reading pretraining of the embedded tiny model: a stand-in for the language pretraining a real VLM has.

Qwen2.5-VL arrives at EPL able to quote its prompt: asked for the position of "object 3" in a list, it
copies the three numbers. A randomly initialised model cannot, and EPL data teaches it slowly, because in
a trajectory only a few tokens of a response are copies, among many template tokens (docs/results.md,
"The copy needs a warm-up"). Every response of this corpus is a copy of something in its prompt: an entry
looked up by key, a list repeated in order, the key that holds a value, an action of the interaction
history, the position of a named object, a line of text word for word, the numbered entry of a name.
Nothing in it is about the tasks (no instructions, plans, gripper rules or images), so EPL still has to
teach all of that. The kinds
differ in how hard the copy is; `line`, the easiest, is meant to be learnt first (docs/epl.md).

The text uses the vocabulary the agent's prompts use (JSON lists, object names, 7-number actions), as a
pretraining corpus would contain such text; the numbers are uniform in the action ranges.
"""
from __future__ import annotations

import json
import random

from era_ros.contract.action_space import ALFRED_OBJECTS, ANGLE_RANGE, COLORS, POSITION_RANGE, Skill, every_skill_name
from era_ros.agent_framework.prompts import format_skill_set, history_entry
from trainer.epl.sample import READING, Sample

NAMES = ("star", "cube", "cylinder", "moon", "triangular prism", "container", "sponge", "shape sorter")


def _position(rng: random.Random) -> list[int]:
    return [rng.randint(*POSITION_RANGE) for _ in range(3)]


def _action(rng: random.Random) -> list[int]:
    return _position(rng) + [rng.randint(*ANGLE_RANGE) for _ in range(3)] + [rng.randint(0, 1)]


def _lookup(rng: random.Random, table: dict[str, list[int]]) -> tuple[str, str]:
    key = rng.choice(list(table))
    return f"What is the position of {key}?", str(table[key])


def _repeat(rng: random.Random, table: dict[str, list[int]]) -> tuple[str, str]:
    return "List every position in order.", ", ".join(str(v) for v in table.values())


def _reverse(rng: random.Random, table: dict[str, list[int]]) -> tuple[str, str]:
    key = rng.choice(list(table))
    return f"Which one is at {table[key]}?", key


def _numbered(rng: random.Random) -> tuple[str, str]:
    table = {f"object {i}": _position(rng) for i in range(1, rng.randint(2, 6) + 1)}
    question, answer = rng.choice((_lookup, _repeat, _reverse))(rng, table)
    return f"additional_info: {json.dumps(table)}\n{question}", answer


def _named(rng: random.Random) -> tuple[str, str]:
    names = [f"{c} {n}" for c, n in zip(rng.sample(COLORS, 5), rng.sample(NAMES, 5))][:rng.randint(2, 5)]
    table = {f"the {name}": _position(rng) for name in names}
    seen = ", ".join(f"a {name} at {pos}" for name, pos in zip(names, table.values()))
    question, answer = rng.choice((_lookup, _repeat, _reverse))(rng, table)
    return f"I can see {seen}.\n{question}", answer


def _history(rng: random.Random) -> tuple[str, str]:
    steps = [history_entry(i, "I will continue.", str(_action(rng)), "Last action was successful.")
             for i in range(rng.randint(1, 3))]
    k = rng.randrange(len(steps))
    question = rng.choice((f"What was the action of step {k}?", "What was the last action?"))
    answer = steps[k if "step" in question else -1]["action"]
    return f"interaction_history: {json.dumps(steps)}\n{question}", answer


WORDS = ("put", "pick", "up", "place", "heat", "chill", "clean", "slice", "find", "open", "close", "turn", "on",
         "off", "move", "stack", "a", "an", "the", "two", "in", "into", "of", "and", "then", "it", "apple", "mug",
         "egg", "spoon", "bowl", "cup", "plate", "knife", "bread", "tomato", "lettuce", "potato", "book", "fridge",
         "microwave", "cabinet", "drawer", "table", "counter", "sink", "lamp", "shelf", "box", "red", "green")
KEYS = ("instruction", "note", "message", "title")


def _sentence(rng: random.Random) -> tuple[str, str]:
    """A line of free text repeated word for word (the high-level thought quotes its instruction so):
    random words, so the line can only be copied, never recalled."""
    keys = rng.sample(KEYS, rng.randint(1, 3))
    lines = {k: " ".join(rng.choice(WORDS) for _ in range(rng.randint(3, 12))).capitalize() + "." for k in keys}
    key = rng.choice(keys)
    return "\n".join(f"{k}: {v}" for k, v in lines.items()) + f"\nRepeat the {key}.", lines[key]


def _line(rng: random.Random) -> tuple[str, str]:
    """One line of distinct words repeated: the easy copy. No word occurs twice in the line, so the word
    after the last one copied is never in doubt; learnt first, it makes the harder kinds learnable
    (docs/results.md, "The copy needs a warm-up")."""
    key = rng.choice(KEYS)
    line = " ".join(rng.sample(WORDS, rng.randint(3, 12))).capitalize() + "."
    return f"{key}: {line}\nRepeat the {key}.", line


def _entry(rng: random.Random, names: list[str]) -> tuple[str, str]:
    entries = [Skill(i, name) for i, name in enumerate(names)]
    asked = rng.choice(entries)
    return f"actions: {format_skill_set(entries)}\nWhich entry is '{asked.name}'?", f"[{asked.id}, '{asked.name}']"


def _word_ids(rng: random.Random) -> tuple[str, str]:
    """The entry of a one-word name in a numbered list, written as the agent writes its action: the id
    comes first, so it must be found by the name that follows it in the list. The easy form of ``ids``."""
    return _entry(rng, rng.sample(WORDS, rng.randint(3, 20)))


def _ids(rng: random.Random) -> tuple[str, str]:
    """The entry of a name of several words, which share their words with other names (as 'find a Mug'
    and 'pick up the Mug' do), so only the whole name picks the entry."""
    # dict, not set: a set's order of strings changes with the process's hash seed, and the corpus must not
    heads = list(dict.fromkeys(" ".join(rng.sample(WORDS, rng.randint(1, 3))) for _ in range(rng.randint(2, 6))))
    tails = rng.sample(WORDS, rng.randint(2, 9))
    pairs = [f"{h} {t}" for h in heads for t in tails]     # all distinct: a head is all but the last word
    return _entry(rng, rng.sample(pairs, min(len(pairs), rng.randint(4, 45))))


def _skill_ids(rng: random.Random) -> tuple[str, str]:
    """The entry of a skill name in a skill set of the agent's own kind, grouped by verb as the simulator
    groups it (every verb for each of 2-8 objects, where the simulator lists only the verbs an object
    allows): the lookup the high-level action needs, on the names it is made of."""
    return _entry(rng, every_skill_name(tuple(rng.sample(ALFRED_OBJECTS, rng.randint(2, 8)))))


KINDS = {kind.__name__[1:]: kind
         for kind in (_numbered, _named, _history, _sentence, _line, _word_ids, _ids, _skill_ids)}
DEFAULT_KINDS = ("numbered", "named", "history", "sentence")


def reading_samples(count: int, seed: int = 0, kinds: tuple[str, ...] = DEFAULT_KINDS) -> list[Sample]:
    """``count`` text-only samples of the given kinds (drawn uniformly), the same for the same arguments."""
    unknown = set(kinds) - set(KINDS)
    if unknown or not kinds:
        raise ValueError(f"unknown reading kind(s) {sorted(unknown)}; choose from {sorted(KINDS)}")
    rng = random.Random(seed)
    samples = []
    for i in range(count):
        name = rng.choice(kinds)
        user, response = KINDS[name](rng)
        samples.append(Sample(READING, "", user, None, response, subtype=name, step=i))
    return samples
