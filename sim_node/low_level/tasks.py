"""EB-Manipulation's four task families in the five subsets: the scene each episode gets, the words of its
instruction, and the goal predicates behind them.

Subsets change only how the instruction refers to things (EmbodiedBench's design): ``base`` names shapes
and colours, ``complex`` chains two goals in one longer instruction, ``visual`` refers by appearance
(colour alone, or the look of a shape), ``common`` by common-sense association ("shaped like a die", "the
colour of fresh grass"), ``spatial`` by position from the camera's view (leftmost, second from the right,
behind X). Every plain object in an episode has its own shape and every item its own colour, so each
reference picks out exactly one thing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from era_ros.contract.action_space import COLORS
from sim_node.low_level.scene import Item, Scene, color_distance_ok
from sim_node.low_level.shapes import PLAIN_SHAPES
from sim_node.simulator import Task

FAMILIES = ("pick_and_place", "stack", "shape_sorter", "wipe")
FLAT_TOPPED = ("cube", "cylinder")      # a base others can be stacked on

APPEARANCE = {"star": "object with five points", "moon": "crescent-shaped object",
              "triangular prism": "object with triangular ends", "cylinder": "round object with flat ends",
              "cube": "object with six square faces", "sponge": "soft rectangular block"}
COMMON_SHAPE = {"star": "object shaped like what twinkles in the night sky",
                "moon": "object shaped like what lights up the night and has phases",
                "cube": "object shaped like a die", "cylinder": "object shaped like a soda can",
                "triangular prism": "object shaped like a camping tent",
                "sponge": "thing you would use to scrub dishes"}
COMMON_COLOR = {"red": "the colour of a ripe strawberry", "yellow": "the colour of a ripe banana",
                "green": "the colour of fresh grass", "white": "the colour of fresh snow",
                "black": "the colour of coal", "purple": "the colour of grapes", "gray": "the colour of an elephant",
                "azure": "the colour of a clear sky", "lime": "the colour of a lime", "olive": "the colour of an olive",
                "maroon": "the colour of red wine", "navy": "the colour of a sailor's uniform"}
ORDINALS = ("leftmost object", "rightmost object", "second object from the left", "second object from the right")
SPATIAL_GAP = 0.045        # objects referred to by order are at least this far apart in y (m)


@dataclass(frozen=True)
class Goal:
    """One goal predicate: ``kind(subject, target)`` evaluated on the physics state by the scene."""

    kind: str            # inContainer | stacked | inSorterSlot | wiped
    subject: str
    target: str = ""

    def text(self) -> str:
        return f"{self.kind}({self.subject})" if not self.target else f"{self.kind}({self.subject}, {self.target})"


@dataclass(frozen=True)
class LayoutConfig:
    object_radius: float = field(default=0.045, metadata={"help": "clearance radius of a shape (m)"})
    stack_radius: float = field(default=0.07, metadata={
        "help": "clearance radius of a shape in stacking tasks: the hand (20 cm across) must pass over a stack"})
    container_radius: float = field(default=0.09, metadata={"help": "clearance radius of a container (m)"})
    sorter_radius: float = field(default=0.15, metadata={"help": "clearance radius of the shape sorter (m)"})
    area_radius: float = field(default=0.09, metadata={"help": "clearance radius of a wipe area (m)"})
    sorter_slots: int = field(default=3, metadata={"help": "openings in the shape sorter"})


class Builder:
    """Places items with distinct colours and clear footprints, and words references to them."""

    def __init__(self, scene: Scene, rng: np.random.Generator, subset: str, layout: LayoutConfig):
        self.scene, self.rng, self.subset, self.layout = scene, rng, subset, layout
        self.taken: list[tuple[np.ndarray, float]] = []
        self.colors: list[str] = []
        self.plain: list[Item] = []
        self.positions: dict[str, np.ndarray] = {}
        self.ordinal_refs: list[Item] = []
        self.object_radius = layout.object_radius

    # ------------------------------------------------------------------ placing
    def color(self, nameable: bool = False) -> str:
        """A colour unlike every one used so far; ``nameable``: one the common subset can describe."""
        pool = [c for c in (COMMON_COLOR if nameable else COLORS)
                if all(color_distance_ok(c, u) for u in self.colors)]
        c = str(pool[int(self.rng.integers(len(pool)))])
        self.colors.append(c)
        return c

    def _xy(self, radius: float, xy=None) -> np.ndarray:
        if xy is None:
            return self.scene.sample_xy(self.rng, radius, self.taken)
        self.taken.append((np.asarray(xy), radius))
        return np.asarray(xy)

    def shape(self, type_: str, xy=None) -> Item:
        xy = self._xy(self.object_radius, xy)
        item = self.scene.add_object(type_, self.color(), xy, float(self.rng.uniform(-math.pi / 6, math.pi / 6)))
        self.positions[item.name] = xy
        if type_ != "sponge":
            self.plain.append(item)
        return item

    def shapes(self, count: int, flat: int = 0) -> list[Item]:
        """``count`` shapes of distinct types, the first ``flat`` of them flat-topped. In the spatial
        subset the second is often put right behind the first, so that "behind" has something to say."""
        flats = [t for t in FLAT_TOPPED if t not in (p.type for p in self.plain)]
        self.rng.shuffle(flats)
        types = flats[:flat]
        rest = [t for t in PLAIN_SHAPES if t not in types and t not in (p.type for p in self.plain)]
        self.rng.shuffle(rest)
        types += rest[:count - len(types)]
        items = [self.shape(types[0])]
        for t in types[1:]:
            xy = None
            if self.subset == "spatial" and len(items) == 1 and self.rng.random() < 0.5:
                xy = self._behind_spot(self.positions[items[0].name])
            items.append(self.shape(t, xy))
        return items

    def _behind_spot(self, front: np.ndarray) -> np.ndarray | None:
        """A free, reachable spot 11 cm further from the camera than ``front``, or None."""
        xy = front + np.array([-2.2 * self.object_radius, float(self.rng.uniform(-0.015, 0.015))])
        c, base = self.scene.cfg, np.asarray(self.scene.panda.cfg.base_position[:2])
        free = all(np.linalg.norm(xy - q) >= self.object_radius + r for q, r in self.taken)
        reach = c.reach[0] <= float(np.linalg.norm(xy - base)) <= c.reach[1]
        return xy if free and reach and xy[0] >= c.workspace_x[0] else None

    def container(self) -> Item:
        xy = self._xy(self.layout.container_radius)
        item = self.scene.add_container(self.color(self.subset == "common"), xy)
        self.positions[item.name] = xy
        return item

    def sorter(self, shapes: list[str]) -> Item:
        slots = list(shapes) + [s for s in self.rng.permutation(PLAIN_SHAPES) if s not in shapes]
        slots = [str(s) for s in slots[:self.layout.sorter_slots]]
        self.rng.shuffle(slots)
        xy = self._xy(self.layout.sorter_radius, self.scene.sample_xy(self.rng, self.layout.sorter_radius, [],
                                                                      margin=0.09))
        item = self.scene.add_sorter(self.color(), xy, slots)
        self.positions[item.name] = xy
        return item

    def area(self) -> Item:
        xy = self._xy(self.layout.area_radius)
        item = self.scene.add_wipe_area(self.color(self.subset == "common"), xy)
        self.positions[item.name] = xy
        return item

    # ------------------------------------------------------------------ referring
    def ref(self, item: Item, among: list[Item] | None = None) -> str:
        """How this subset's instruction names the item (``among``: its peers, for spatial order)."""
        s = self.subset
        if item.type in ("container", "area"):
            if s == "common":
                noun = "spot" if item.type == "area" else "container"
                return f"the {noun} that has {COMMON_COLOR[item.color]}"
            if s == "spatial" and among and len(among) > 1:
                return f"the {self._side(item, among)} {item.type}"
            noun = "patch" if item.type == "area" and s == "visual" else item.type
            return f"the {item.color} {noun}"
        if s == "visual":
            if item.type == "sponge" or self.rng.random() < 0.5:
                return f"the {item.color} {APPEARANCE[item.type]}" if item.type == "sponge" else f"the {item.color} object"
            return f"the {APPEARANCE[item.type]}"
        if s == "common":
            return f"the {COMMON_SHAPE[item.type]}"
        if s == "spatial" and item.type != "sponge":
            front = self._in_front_of(item)
            if front is not None:
                return f"the object behind the {front.type}"
            self.ordinal_refs.append(item)
            return f"the {ORDINALS[self._ordinal(item)]}"
        return f"the {item.type}"

    def _side(self, item: Item, among: list[Item]) -> str:
        ys = sorted(self.positions[o.name][1] for o in among)
        return "left" if self.positions[item.name][1] == ys[0] else "right"

    def _ordinal(self, item: Item) -> int:
        order = sorted(self.plain, key=lambda o: self.positions[o.name][1])
        k = order.index(item)
        options = [i for i, pos in enumerate((k == 0, k == len(order) - 1, k == 1, k == len(order) - 2)) if pos]
        return options[int(self.rng.integers(len(options)))]

    def _behind(self, back: Item, front: Item) -> bool:
        """Seen from the camera (at +x), ``back`` is right behind ``front``: further away, same line of sight."""
        d = self.positions[front.name] - self.positions[back.name]
        return 0.07 <= d[0] <= 0.2 and abs(d[1]) < 0.04

    def _in_front_of(self, item: Item) -> Item | None:
        """The one object ``item`` is behind, when nothing else is behind that object too."""
        fronts = [o for o in self.plain if o is not item and self._behind(item, o)]
        if len(fronts) != 1:
            return None
        backs = [o for o in self.plain if o is not fronts[0] and self._behind(o, fronts[0])]
        return fronts[0] if backs == [item] else None

    def spatially_clear(self) -> bool:
        """Every object named by its order from the left is clearly apart from its neighbours in y."""
        ys = {o.name: self.positions[o.name][1] for o in self.plain}
        return all(abs(ys[o.name] - y) >= SPATIAL_GAP for o in self.ordinal_refs for n, y in ys.items() if n != o.name)


def _pick_and_place(b: Builder) -> tuple[str, list[Goal]]:
    containers = [b.container(), b.container()]
    target = containers[int(b.rng.integers(2))]
    if b.subset == "complex":
        first, second, _ = b.shapes(3)
        text = (f"Pick up {b.ref(first)} and place it into {b.ref(target, containers)}, "
                f"then put {b.ref(second)} into the same container.")
        return text, [Goal("inContainer", first.name, target.name), Goal("inContainer", second.name, target.name)]
    objects = b.shapes(3)
    obj = objects[int(b.rng.integers(3))]
    return (f"Pick up {b.ref(obj)} and place it into {b.ref(target, containers)}.",
            [Goal("inContainer", obj.name, target.name)])


def _stack(b: Builder) -> tuple[str, list[Goal]]:
    b.object_radius = b.layout.stack_radius
    if b.subset == "complex":
        bottom, middle, top, _ = b.shapes(4, flat=2)
        text = (f"Stack {b.ref(middle)} on top of {b.ref(bottom)}, and then stack {b.ref(top)} "
                f"on top of {b.ref(middle)}.")
        return text, [Goal("stacked", middle.name, bottom.name), Goal("stacked", top.name, middle.name)]
    base, top, _ = b.shapes(3, flat=1)
    return f"Stack {b.ref(top)} on top of {b.ref(base)}.", [Goal("stacked", top.name, base.name)]


def _shape_sorter(b: Builder) -> tuple[str, list[Goal]]:
    n = 2 if b.subset == "complex" else 1
    types = [str(t) for t in b.rng.permutation(PLAIN_SHAPES)[:n]]
    sorter = b.sorter(types)
    targets = [b.shape(t) for t in types]
    b.shapes(3 - n)
    goals = [Goal("inSorterSlot", t.name, sorter.name) for t in targets]
    if n == 2:
        return (f"Put {b.ref(targets[0])} into the shape sorter, and after that put {b.ref(targets[1])} "
                f"into the shape sorter too."), goals
    return f"Put {b.ref(targets[0])} into the shape sorter.", goals


def _wipe(b: Builder) -> tuple[str, list[Goal]]:
    areas = [b.area()] + ([b.area()] if b.subset in ("visual", "common", "spatial") else [])
    area = areas[int(b.rng.integers(len(areas)))]
    sponge = b.shape("sponge")
    if b.subset == "complex":
        container = b.container()
        b.shapes(1)
        return (f"Pick up {b.ref(sponge)}, wipe {b.ref(area)} with it, and then drop it into {b.ref(container)}.",
                [Goal("wiped", area.name), Goal("inContainer", sponge.name, container.name)])
    b.shapes(2)
    return f"Wipe {b.ref(area, areas)} with {b.ref(sponge)}.", [Goal("wiped", area.name)]


FAMILY_BUILDERS = {"pick_and_place": _pick_and_place, "stack": _stack, "shape_sorter": _shape_sorter,
                   "wipe": _wipe}


def generate(scene_factory, subset: str, rng: np.random.Generator, layout: LayoutConfig = LayoutConfig(),
             family: str | None = None) -> tuple[Scene, Task]:
    """Build one episode. ``scene_factory()`` gives an empty scene; a layout that would make a spatial
    reference ambiguous is rebuilt (deterministically, from the same generator)."""
    family = family or str(FAMILIES[int(rng.integers(len(FAMILIES)))])
    while True:
        scene = scene_factory()
        b = Builder(scene, rng, subset, layout)
        text, goals = FAMILY_BUILDERS[family](b)
        if subset != "spatial" or b.spatially_clear():
            break
    targets = list(dict.fromkeys(name for g in goals for name in (g.subject, g.target) if name))
    task = Task(task_type=family, instruction=text, subgoals=[g.text() for g in goals],
                params={"goals": goals, "targets": targets})
    return scene, task
