"""The two action spaces of the paper and the discrete units they are written in.

Low level (EB-Manipulation): ``[X, Y, Z, Roll, Pitch, Yaw, Gripper]``, positions on a 0..100 grid over
EmbodiedBench's scene bounds (1 cm bins), angles in units of 3 degrees (0..120 covers -180..180), gripper
1 = open, 0 = closed. High level (EB-ALFRED): ``[id, 'name']`` into a numbered skill set built from the
nine verbs of the paper's system prompt. Every part of the system (simulator, driver, parser, datasets)
converts through this module so the units cannot drift apart.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# EmbodiedBench's scene bounds in the world frame (metres) and its 100-bin grid.
GRID_MIN = np.array([-0.3, -0.5, 0.6])   # the upper bound is GRID_MIN + GRID_BINS * GRID_RESOLUTION
GRID_BINS = 100
GRID_RESOLUTION = 0.01

# Ranges the system prompt allows the model to write (inclusive).
POSITION_RANGE = (0, 100)
ANGLE_RANGE = (0, 120)
ANGLE_UNIT_DEG = 3.0
GRIPPER_VALUES = (0, 1)
GRIPPER_OPEN, GRIPPER_CLOSED = 1, 0
LOW_LEVEL_ARITY = 7
LOW_LEVEL_FIELDS = ("X", "Y", "Z", "Roll", "Pitch", "Yaw", "Gripper")

# The paper's colour space for EB-Manipulation objects.
COLORS = ("red", "maroon", "lime", "green", "blue", "navy", "yellow", "cyan", "magenta", "silver",
          "gray", "olive", "purple", "teal", "azure", "violet", "rose", "black", "white")

# The verbs of the EB-ALFRED prompt, in its order, each with the skill name it makes of an object ("{}",
# always last). Put down and drop act on whatever is in hand, so their names hold no object. Recorded bags
# hold these exact strings, so a change here breaks replaying them.
SKILL_NAMES = {"find": "find a {}", "pick up": "pick up the {}", "put down": "put down the object in hand",
               "drop": "drop the object in hand", "open": "open the {}", "close": "close the {}",
               "turn on": "turn on the {}", "turn off": "turn off the {}", "slice": "slice the {}"}

# ALFRED object classes (receptacles, fixtures and pickables) that skill names are made of: the simulator's
# and more, so the embedded model's tokenizer and reading corpus know names a real scene may hold.
ALFRED_OBJECTS = ("Apple", "Bread", "Tomato", "Lettuce", "Potato", "Egg", "Mug", "Cup", "Bowl", "Plate", "Pot",
                  "Pan", "Knife", "ButterKnife", "Fork", "Spoon", "Spatula", "Ladle", "Kettle", "SoapBottle",
                  "DishSponge", "Cloth", "Towel", "Book", "CD", "CellPhone", "CreditCard", "KeyChain",
                  "Pencil", "Pen", "Pillow", "RemoteControl", "Watch", "Vase", "Statue", "Box", "Laptop",
                  "AlarmClock", "BaseballBat", "TennisRacket", "Candle", "ToiletPaper", "SprayBottle",
                  "Fridge", "Microwave", "CounterTop", "Sink", "SinkBasin", "DiningTable", "CoffeeMachine",
                  "Cabinet", "Drawer", "Shelf", "Sofa", "ArmChair", "Bed", "Desk", "SideTable", "Dresser",
                  "GarbageCan", "StoveBurner", "Toilet", "Bathtub", "DeskLamp", "FloorLamp", "Safe", "Faucet")


def skill_takes_object(verb: str) -> bool:
    return "{}" in SKILL_NAMES[verb]


def skill_name(verb: str, target: str = "") -> str:
    """A skill-set name, e.g. ("find", "Apple") -> "find a Apple": the simulator and the tokenizer corpus
    both write names through here, so they cannot drift apart."""
    if skill_takes_object(verb) != bool(target):
        raise ValueError(f"'{verb}' takes {'an object' if skill_takes_object(verb) else 'no object'}, got {target!r}")
    return SKILL_NAMES[verb].format(target)


def every_skill_name(objects: tuple[str, ...] = ALFRED_OBJECTS) -> list[str]:
    """Every name `skill_name` can write of these objects (the object-free ones once), in SKILL_NAMES' order."""
    return [skill_name(verb, obj) if skill_takes_object(verb) else skill_name(verb)
            for verb in SKILL_NAMES for obj in (objects if skill_takes_object(verb) else ("",))]


def parse_skill_name(name: str) -> tuple[str, str] | None:
    """(verb, object) of a name `skill_name` writes, the object '' for put down and drop; None for any other
    text, so a reader can tell a skill-set name from free text."""
    for verb, template in SKILL_NAMES.items():
        head, slot, _ = template.partition("{}")
        if not slot and name == template:
            return verb, ""
        if slot and name.startswith(head) and len(name) > len(head):
            return verb, name[len(head):]
    return None


def world_to_grid(position) -> np.ndarray:
    """Metres (world frame) -> integer grid indices, clipped to 0..99 like EmbodiedBench."""
    p = np.asarray(position, dtype=float)
    idx = np.floor((p - GRID_MIN) / GRID_RESOLUTION + 1e-9).astype(int)
    return np.clip(idx, 0, GRID_BINS - 1)


def grid_to_world(index) -> np.ndarray:
    """Grid indices -> metres at the bin centre. Index 100 (allowed by the prompt) maps past the last bin."""
    i = np.asarray(index, dtype=float)
    return GRID_MIN + GRID_RESOLUTION * i + GRID_RESOLUTION / 2


def angle_to_deg(index) -> np.ndarray:
    """Discrete angle units -> degrees (0 -> -180, 60 -> 0, 120 -> 180)."""
    return np.asarray(index, dtype=float) * ANGLE_UNIT_DEG - 180.0


def deg_to_angle(deg) -> np.ndarray:
    """Degrees -> nearest discrete angle unit, wrapped into -180..180 first."""
    d = (np.asarray(deg, dtype=float) + 180.0) % 360.0 - 180.0
    return np.clip(np.rint((d + 180.0) / ANGLE_UNIT_DEG).astype(int), *ANGLE_RANGE)


def low_level_violation(vector) -> str | None:
    """Why a 7-D action is not executable, or None if it is. Used by the parser and by every driver."""
    values = list(vector)
    if len(values) != LOW_LEVEL_ARITY:
        return f"expected {LOW_LEVEL_ARITY} values [X, Y, Z, Roll, Pitch, Yaw, Gripper], got {len(values)}"
    for name, v in zip(LOW_LEVEL_FIELDS, values):
        v = float(v)
        if not np.isfinite(v):
            return f"{name} is not a finite number ({v})"
        if v != int(v):
            return f"{name} must be an integer, got {v}"
        if name == "Gripper":
            if int(v) not in GRIPPER_VALUES:
                return f"Gripper must be 0 (close) or 1 (open), got {int(v)}"
            continue
        lo, hi = POSITION_RANGE if name in ("X", "Y", "Z") else ANGLE_RANGE
        if not lo <= v <= hi:
            return f"{name}={int(v)} is out of range [{lo}, {hi}]"
    return None


@dataclass(frozen=True)
class Skill:
    """One entry of a high-level skill set, shown to the model as ``[id, 'name']``."""

    id: int
    name: str


def skill_violation(skill_id: int, skill_name: str, skills: list[Skill]) -> str | None:
    """Why ``[skill_id, skill_name]`` is not in the skill set, or None if it is."""
    if not 0 <= skill_id < len(skills):
        return f"action id {skill_id} is not in the skill set (0 - {len(skills) - 1})"
    expected = skills[skill_id].name
    if skill_name.strip().lower() != expected.lower():
        return f"action id {skill_id} is '{expected}', not '{skill_name}'"
    return None
