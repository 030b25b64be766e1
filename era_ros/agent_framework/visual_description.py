"""The paper's rule-based visual description for EB-Manipulation (seed appendix "Rule-based Visual
Description Generation"), written and read in one place: the simulator and the trainer write it (ground
truth per step, datasets), the reward reads the agent's own description back to score its grounding (q_t).

The algorithm has two stages: classify each object's rendered colour to the nearest canonical colour
name, then compose "From left to right, I can see a red star at [35, 15, 17], ... and an azure cube at
[..]." Left to right is the camera's view; in EmbodiedBench's frame (camera in front of the table looking
back at the robot) that is world Y ascending, which is also how the paper's reward orders the ground
truth (``GetGroundTruthObjects`` sorts by ``pose[1]``) and how ``additional_info`` lists objects.
"""
from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from era_ros.contract.action_space import COLORS
from era_ros.contract.messages import ObjectState

# Canonical colour map kappa (RLBench's colour table, which EB-Manipulation inherits), RGB in [0, 1].
COLOR_RGB: dict[str, tuple[float, float, float]] = {
    "red": (1.0, 0.0, 0.0), "maroon": (0.5, 0.0, 0.0), "lime": (0.0, 1.0, 0.0), "green": (0.0, 0.5, 0.0),
    "blue": (0.0, 0.0, 1.0), "navy": (0.0, 0.0, 0.5), "yellow": (1.0, 1.0, 0.0), "cyan": (0.0, 1.0, 1.0),
    "magenta": (1.0, 0.0, 1.0), "silver": (0.75, 0.75, 0.75), "gray": (0.5, 0.5, 0.5),
    "olive": (0.5, 0.5, 0.0), "purple": (0.5, 0.0, 0.5), "teal": (0.0, 0.5, 0.5), "azure": (0.0, 0.5, 1.0),
    "violet": (0.5, 0.0, 1.0), "rose": (1.0, 0.0, 0.5), "black": (0.0, 0.0, 0.0), "white": (1.0, 1.0, 1.0),
}
assert tuple(COLOR_RGB) == COLORS, "the colour map must cover exactly the prompt's colour space"

UNKNOWN_COLOR = "unknown"
PREFIX = "From left to right, I can see "


def classify_color(rgb: Sequence[float] | None) -> str:
    """Nearest canonical colour in normalised RGB (stage i); 'unknown' when the simulator gave none."""
    if rgb is None or len(rgb) < 3:
        return UNKNOWN_COLOR
    v = np.asarray(rgb[:3], dtype=float)
    names = list(COLOR_RGB)
    dists = [float(np.linalg.norm(v - np.asarray(COLOR_RGB[n]))) for n in names]
    return names[int(np.argmin(dists))]


def left_to_right(objects: Sequence[ObjectState]) -> list[ObjectState]:
    """Camera left-to-right order = world Y ascending (stable, so ties keep the caller's order)."""
    return sorted(objects, key=lambda o: o.position[1])


def label(obj: ObjectState) -> str:
    """Colour-prefixed label. The seed drops the first token of a real name ('object star' -> 'star')
    except for its exception set {sponge, shape sorter}, kept whole; our ``type`` is already that
    remainder (and 'sponge' / 'shape sorter' whole), so the label is colour + type in every case."""
    color = obj.color or UNKNOWN_COLOR
    return f"{color} {obj.type}"


def article(text: str) -> str:
    return "an" if text[:1].lower() in "aeiou" else "a"


def describe(objects: Sequence[ObjectState]) -> str:
    """Sentence for objects already in left-to-right order (stage ii); grid coordinates as written
    in the prompt's ``additional_info``."""
    phrases = []
    for o in objects:
        text = label(o)
        grid = ", ".join(str(int(g)) for g in o.grid)
        phrases.append(f"{article(text)} {text} at [{grid}]")
    if not phrases:
        return PREFIX + "nothing."
    if len(phrases) == 1:
        body = phrases[0]
    elif len(phrases) == 2:
        body = f"{phrases[0]} and {phrases[1]}"
    else:
        body = ", ".join(phrases[:-1]) + ", and " + phrases[-1]
    return PREFIX + body + "."


# --- reading a description back (the reward's q_t) ---------------------------------------------------

_COORDINATES = re.compile(r"\[[^\[\]]*\]")
_CLAUSE_BREAK = re.compile(r"[,;.:\n]|\band\b")
_WORD = re.compile(r"[a-z]+")
_ARTICLES = {"a", "an", "the"}
# Words that end an object's type: "a red star at [...]", "a teal cube next to ...".
_TYPE_ENDS = {"at", "on", "in", "near", "next", "beside", "behind", "located", "placed", "positioned",
              "which", "that", "with", "to", "is", "of", "from"}
_COORDINATE_MARK = "xcoordinatex"


def normalize_type(text: str) -> str:
    """'Shape_Sorter' and 'shape sorter' are the same type."""
    return " ".join(_WORD.findall(text.lower()))


def _type_after(words: list[str]) -> str:
    type_words = []
    for w in words:
        if w in _TYPE_ENDS or w in COLORS or w == _COORDINATE_MARK:
            break
        type_words.append(w)
    return " ".join(type_words)


def parse_visual_description(text: str) -> list[tuple[str, str]]:
    """(type, colour) of each object mentioned, in the order written, from free text.

    Every colour of the paper's colour space starts a mention ("a red star", "... next to a lime moon");
    the type is the words after it up to one like "at". A clause with a coordinate but no known colour
    ("an orange cylinder at [54, 81, 18]") is still an object, with colour "", so the ones after it stay
    aligned with the ground truth.
    """
    marked = _COORDINATES.sub(f" {_COORDINATE_MARK} ", text.lower())
    mentions = []
    for clause in _CLAUSE_BREAK.split(marked):
        words = _WORD.findall(clause)
        starts = [i for i, w in enumerate(words) if w in COLORS]
        if starts:
            mentions += [(_type_after(words[i + 1:]), words[i]) for i in starts]
        elif _COORDINATE_MARK in words:
            articles = [i for i, w in enumerate(words) if w in _ARTICLES]
            mentions.append((_type_after(words[articles[-1] + 1:] if articles else words), ""))
    return mentions


def description_match_ratio(description: str, objects_left_to_right: list[ObjectState]) -> float:
    """q_t: the fraction of ground-truth objects whose (type, colour) the description gets at its position."""
    if not objects_left_to_right:
        raise ValueError("q_t is undefined without ground-truth objects")
    truth = [(normalize_type(o.type), o.color.lower()) for o in objects_left_to_right]
    predicted = parse_visual_description(description)
    return sum(p == t for p, t in zip(predicted, truth)) / len(truth)
