"""Renumbered skill lists: copies of high-level trajectory samples whose skill list is in another order.

A high-level action is ``[id, 'name']`` and the id must be copied from the episode's numbered skill list in
the system prompt. The lists are grouped by verb, so an id is partly predictable from the name alone, and
a model can lower its loss with that guess without ever learning the copy. A copy of a sample with the
list shuffled and every id in it renumbered (the system prompt, the history, the response) is as valid a
turn as the original, and in it only reading the list gives the id. Ours, not the paper's.
"""
from __future__ import annotations

import random
import re
from collections.abc import Sequence
from dataclasses import replace

from era_ros.agent_framework.prompts import system_prompt
from era_ros.contract.action_space import Skill
from trainer.epl.sample import Sample

# Where an id appears outside the list: an action "[34, 'close the Microwave']" (the response, the
# history, a reflection citing the last action) and a refusal "action id 25 is ..." (feedback).
_ACTION = re.compile(r"\[(\d+), '([^']*)'\]")
_REFUSAL = re.compile(r"action id (\d+)")
_QUOTE = re.compile(r"\(id (\d+)\)")   # a named skill list's or a named plan's quote of an id


def shuffled(skills: Sequence[Skill], rng: random.Random) -> tuple[list[Skill], dict[int, int]]:
    """The same skills numbered 0.. in a random order, and the map from each old id to its new one."""
    order = list(skills)
    rng.shuffle(order)
    return [Skill(id=i, name=s.name) for i, s in enumerate(order)], {s.id: i for i, s in enumerate(order)}


def renumber_text(text: str, new_ids: dict[int, int]) -> str:
    """``text`` with every action id and refused id replaced by its new one (an id outside the list stays)."""
    text = _ACTION.sub(lambda m: f"[{new_ids.get(int(m[1]), int(m[1]))}, '{m[2]}']", text)
    text = _QUOTE.sub(lambda m: f"(id {new_ids.get(int(m[1]), int(m[1]))})", text)
    return _REFUSAL.sub(lambda m: f"action id {new_ids.get(int(m[1]), int(m[1]))}", text)


def renumbered_copies(samples: Sequence[Sample], skills: Sequence[Skill], copies: int, seed: str,
                      skill_list: str = "paper") -> list[Sample]:
    """``copies`` renumbered copies of one episode's samples, one shuffle per copy for all its turns (a
    turn's history must use the ids of its own list); ``seed`` (the episode id) makes them reproducible."""
    out = []
    for k in range(copies if skills else 0):
        new_skills, new_ids = shuffled(skills, random.Random(f"{seed}/{k}"))
        out += [replace(s, system=system_prompt(s.level, new_skills, skill_list), user=renumber_text(s.user, new_ids),
                        response=renumber_text(s.response, new_ids)) for s in samples]
    return out
