"""The household things of the EB-ALFRED-like suite, with ALFRED's type names and the properties its
action rules and predicates use (pickupable, openable, toggleable, sliceable, movable receptacle).

Pickable objects collide as boxes whatever they look like (a sphere for an apple): abstracted grasping
attaches them to the hand, and a box cannot roll off a shelf while the episode is being judged.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ObjectType:
    name: str = field(metadata={"help": "ALFRED type, also the first instance's name (Apple, Apple_2, ...)"})
    size: tuple[float, float, float] = field(metadata={"help": "bounding box (m)"})
    rgba: tuple[float, float, float, float] = field(metadata={"help": "colour as rendered"})
    look: str = field(default="box", metadata={"help": "visual: box, sphere, cylinder"})
    sliceable: bool = field(default=False, metadata={"help": "slice is a valid skill on it"})
    receptacle: bool = field(default=False, metadata={"help": "movable receptacle (things can be put in/on it)"})
    appearance: str = field(default="", metadata={"help": "visual subset: how it looks, without its name"})
    common: str = field(default="", metadata={"help": "common subset: a common-sense description"})
    sliced_rgba: tuple[float, float, float, float] = field(default=(0.95, 0.9, 0.7, 1.0), metadata={
        "help": "colour once sliced (the cut face shows)"})


@dataclass(frozen=True)
class FixtureType:
    name: str = field(metadata={"help": "ALFRED type (CounterTop, Fridge, Cabinet, ...)"})
    size: tuple[float, float, float] = field(metadata={"help": "outer width (x), depth (y), height (z) (m)"})
    rgba: tuple[float, float, float, float] = field(metadata={"help": "colour as rendered"})
    kind: str = field(metadata={"help": "surface | door (revolute door box) | drawer (prismatic) | basin | device"})
    toggleable: bool = field(default=False, metadata={"help": "turn on / turn off are valid skills on it"})
    elevation: float = field(default=0.0, metadata={"help": "height of its bottom above the floor (m)"})
    appearance: str = field(default="", metadata={"help": "visual subset: how it looks"})
    common: str = field(default="", metadata={"help": "common subset: what it is for"})

    @property
    def openable(self) -> bool:
        return self.kind in ("door", "drawer")


OBJECTS: dict[str, ObjectType] = {t.name: t for t in (
    ObjectType("Apple", (0.08, 0.08, 0.08), (0.8, 0.08, 0.08, 1), "sphere", sliceable=True,
               appearance="round red fruit", common="fruit that keeps the doctor away"),
    ObjectType("Tomato", (0.07, 0.07, 0.06), (0.95, 0.3, 0.1, 1), "sphere", sliceable=True,
               appearance="small orange-red round vegetable", common="red ingredient of ketchup"),
    ObjectType("Potato", (0.1, 0.07, 0.06), (0.6, 0.45, 0.25, 1), "sphere", sliceable=True,
               appearance="brown lumpy tuber", common="vegetable that french fries are made from"),
    ObjectType("Lettuce", (0.13, 0.13, 0.11), (0.35, 0.75, 0.25, 1), "sphere", sliceable=True,
               appearance="big leafy green head", common="leafy base of a salad"),
    ObjectType("Bread", (0.22, 0.11, 0.1), (0.8, 0.6, 0.3, 1), sliceable=True,
               appearance="brown loaf", common="food you make a sandwich with"),
    ObjectType("Egg", (0.045, 0.045, 0.055), (0.97, 0.95, 0.88, 1), "sphere",
               appearance="small white oval", common="breakfast food with a shell"),
    ObjectType("Mug", (0.08, 0.08, 0.1), (0.15, 0.3, 0.8, 1), "cylinder",
               appearance="blue cylindrical cup", common="thing you drink hot coffee from"),
    ObjectType("Cup", (0.07, 0.07, 0.11), (0.75, 0.9, 0.95, 1), "cylinder",
               appearance="pale glass tumbler", common="thing you pour a glass of water into"),
    ObjectType("Plate", (0.22, 0.22, 0.02), (0.95, 0.95, 0.95, 1), "cylinder", receptacle=True,
               appearance="flat round white dish", common="dish you serve dinner on"),
    ObjectType("Bowl", (0.16, 0.16, 0.06), (0.9, 0.75, 0.3, 1), "cylinder", receptacle=True,
               appearance="deep yellow dish", common="dish you eat cereal from"),
    ObjectType("Spoon", (0.16, 0.035, 0.015), (0.75, 0.75, 0.78, 1),
               appearance="small silver utensil", common="utensil for eating soup"),
    ObjectType("Knife", (0.22, 0.03, 0.015), (0.6, 0.6, 0.65, 1),
               appearance="long grey blade", common="utensil for cutting food"),
    ObjectType("Book", (0.2, 0.15, 0.035), (0.7, 0.15, 0.2, 1),
               appearance="red hardcover", common="thing you read stories in"),
    ObjectType("CellPhone", (0.075, 0.15, 0.012), (0.05, 0.05, 0.05, 1),
               appearance="thin black slab", common="device you call people with"),
)}

FIXTURES: dict[str, FixtureType] = {t.name: t for t in (
    FixtureType("CounterTop", (1.5, 0.6, 0.9), (0.85, 0.85, 0.8, 1), "surface",
                appearance="long pale counter", common="place where food is prepared"),
    FixtureType("DiningTable", (1.2, 0.8, 0.75), (0.55, 0.35, 0.2, 1), "surface",
                appearance="large dark-brown table", common="place where the family eats dinner"),
    FixtureType("SideTable", (0.7, 0.6, 0.6), (0.4, 0.3, 0.25, 1), "surface",
                appearance="small square table", common="small table beside the sofa"),
    FixtureType("Fridge", (0.7, 0.65, 1.6), (0.93, 0.93, 0.95, 1), "door",
                appearance="tall white box with a door", common="appliance that keeps food cold"),
    FixtureType("Microwave", (0.5, 0.38, 0.3), (0.2, 0.2, 0.22, 1), "door", toggleable=True, elevation=0.9,
                appearance="small black box with a door on the counter",
                common="appliance that heats food in a minute"),
    FixtureType("Cabinet", (0.7, 0.5, 0.7), (0.65, 0.45, 0.25, 1), "door",
                appearance="wooden cupboard", common="cupboard where dishes are stored"),
    FixtureType("Drawer", (0.8, 0.5, 0.45), (0.5, 0.55, 0.6, 1), "drawer",
                appearance="grey chest with a pull-out drawer", common="place where cutlery is kept"),
    FixtureType("SinkBasin", (0.6, 0.5, 0.85), (0.7, 0.72, 0.75, 1), "basin",
                appearance="grey basin", common="place where you wash the dishes"),
    FixtureType("Faucet", (0.06, 0.2, 0.3), (0.8, 0.8, 0.85, 1), "device", toggleable=True, elevation=0.85,
                appearance="metal tap", common="thing that gives running water"),
    FixtureType("DeskLamp", (0.2, 0.2, 0.45), (0.3, 0.3, 0.3, 1), "device", toggleable=True, elevation=0.6,
                appearance="small lamp on the side table", common="light you read by"),
)}

# The place (and facing: 0 = front towards -y) of each fixture instance in the one kitchen-living room,
# as (x, y, yaw_deg); a fixture's front is its local -y, turned by yaw. Fixtures stand against the walls
# with their fronts to the middle of the room.
LAYOUT: dict[str, tuple[float, float, float]] = {
    "CounterTop": (-1.0, 2.2, 0.0), "Microwave": (-1.45, 2.3, 0.0),
    "SinkBasin": (1.0, 2.25, 0.0), "Faucet": (1.0, 2.55, 0.0), "Fridge": (2.6, 2.2, 0.0),
    "Cabinet": (-2.6, -2.2, 180.0), "Cabinet_2": (-1.4, -2.2, 180.0), "Cabinet_3": (-0.2, -2.2, 180.0),
    "Drawer": (1.1, -2.2, 180.0), "Drawer_2": (2.3, -2.2, 180.0),
    "DiningTable": (3.2, -0.2, -90.0), "SideTable": (-3.3, 0.4, 90.0), "DeskLamp": (-3.4, 0.6, 90.0),
}
