"""The EB-Manipulation tabletop: a Panda at the table edge, coloured shapes, open containers, a shape
sorter and a wipe area, in EmbodiedBench's world frame (PLATFORM.md: table top z 0.752, base at
(-0.3, 0, 0.752), grid bounds x -0.3..0.7, y -0.5..0.5, z 0.6..1.6).

Fixtures (containers, sorter) are static so that a target cannot be knocked away between the agent's
observation and its action; objects are dynamic and handled only through the gripper's friction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet

from era_ros.contract.action_space import GRID_MIN, world_to_grid
from era_ros.contract.messages import ObjectState
from era_ros.agent_framework.visual_description import COLOR_RGB, classify_color
from sim_node.bodies import box_compound
from sim_node.low_level import checkers
from sim_node.low_level.panda import Panda, PandaConfig
from sim_node.low_level.shapes import SHAPES, create_body, extent, extrude, rgba

TABLE_RGBA = [0.78, 0.66, 0.52, 1.0]
FIXTURE = ("container", "shape sorter", "area")


@dataclass(frozen=True)
class SceneConfig:
    table_top: float = field(default=0.752, metadata={"help": "table surface height (m), RLBench's"})
    workspace_x: tuple[float, float] = field(default=(0.0, 0.42), metadata={"help": "object x range (m)"})
    workspace_y: tuple[float, float] = field(default=(-0.3, 0.3), metadata={"help": "object y range (m)"})
    reach: tuple[float, float] = field(default=(0.33, 0.70), metadata={
        "help": "allowed horizontal distance of any placement from the robot base (m)"})
    container_inner: float = field(default=0.13, metadata={"help": "container inner width (m)"})
    container_wall: float = field(default=0.04, metadata={"help": "container wall height (m)"})
    sorter_hole: float = field(default=0.075, metadata={"help": "shape sorter opening width (m)"})
    sorter_height: float = field(default=0.07, metadata={"help": "shape sorter height (m)"})
    sorter_pitch: float = field(default=0.10, metadata={"help": "distance between sorter openings (m)"})
    area_size: float = field(default=0.12, metadata={"help": "wipe area side (m)"})
    area_cells: int = field(default=3, metadata={"help": "wipe area cells per side (coverage resolution)"})
    wiped_fraction: float = field(default=0.75, metadata={"help": "share of cells that makes an area wiped"})
    camera_eye: tuple[float, float, float] = field(default=(0.80, 0.0, 1.38), metadata={
        "help": "front camera (EmbodiedBench's view: facing the robot, so image left = world -y)"})
    camera_target: tuple[float, float, float] = field(default=(0.15, 0.0, 0.74), metadata={"help": "look-at"})
    camera_fov: float = field(default=50.0, metadata={"help": "vertical field of view (deg)"})



def camera_matrices(c: SceneConfig) -> tuple[list[float], list[float]]:
    """The front camera's view and projection matrices, pybullet's column-major lists. A function of the
    config alone, so a script can project world points into a recorded image the way the sim rendered it."""
    view = pybullet.computeViewMatrix(list(c.camera_eye), list(c.camera_target), [0, 0, 1])
    return view, pybullet.computeProjectionMatrixFOV(c.camera_fov, 1.0, 0.05, 4.0)

@dataclass
class Item:
    """One thing the agent can refer to: its unique name, type and colour as the paper words them."""

    name: str
    type: str
    color: str
    body: int
    height: float = 0.0                                  # bounding-box height (objects)
    slots: list[str] = field(default_factory=list)       # shape sorter: shape of each opening, by y
    coverage: np.ndarray | None = None                   # wipe area: cells a held sponge has passed
    cells: list[int] = field(default_factory=list)       # wipe area: one visual body per cell, row-major
    anchor: np.ndarray | None = None                     # wipe area: its centre (it has no body of its own)


class Scene:
    def __init__(self, p, config: SceneConfig = SceneConfig(), panda: PandaConfig = PandaConfig()):
        self.p, self.cfg = p, config
        top = config.table_top
        half = [0.55, 0.56, 0.02]
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=half),
                          p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=TABLE_RGBA),
                          [0.2, 0.0, top - half[2]])
        self._add_axes()
        self.panda = Panda(p, panda)
        self.items: dict[str, Item] = {}
        self._counts: dict[str, int] = {}

    # ------------------------------------------------------------------ building
    def _name(self, type_: str) -> str:
        self._counts[type_] = self._counts.get(type_, 0) + 1
        return f"{type_.replace(' ', '_')}_{self._counts[type_]}"

    def _add_axes(self) -> None:
        """The prompt's "red XYZ coordinate frame in the top-left corner of the table" (grid origin)."""
        origin = [GRID_MIN[0] + 0.03, GRID_MIN[1] + 0.08, self.cfg.table_top]
        for axis in range(3):
            half = [0.004] * 3
            half[axis] = 0.04
            centre = list(origin)
            centre[axis] += 0.04
            self.p.createMultiBody(0, -1, self.p.createVisualShape(self.p.GEOM_BOX, halfExtents=half,
                                                                   rgbaColor=[1, 0, 0, 1]), centre)

    def add_object(self, type_: str, color: str, xy, yaw: float) -> Item:
        spec = SHAPES[type_]
        h = float(extent(spec)[2])
        body = create_body(self.p, spec, color, [xy[0], xy[1], self.cfg.table_top + h / 2 + 0.001], yaw)
        if type_ == "sponge":   # slides on the table while held, grips in the fingers
            self.p.changeDynamics(body, -1, lateralFriction=0.6)
        item = Item(self._name(type_), type_, color, body, height=h)
        self.items[item.name] = item
        return item

    def _static_boxes(self, boxes, color: str, centre) -> int:
        """Static, so that a target cannot be knocked away (see the module docstring); frame at ``centre``."""
        col, vis = box_compound(self.p, boxes, rgba(color))
        return self.p.createMultiBody(0, col, vis, list(centre))

    def add_container(self, color: str, xy) -> Item:
        """An open box; its frame (the reported position) is the centre of the inner volume."""
        c = self.cfg
        t, w, h = 0.008, c.container_inner / 2, c.container_wall
        boxes = [((w + t, w + t, t / 2), (0, 0, -h / 2 + t / 2)),
                 ((t / 2, w + t, h / 2), (w + t / 2, 0, 0)), ((t / 2, w + t, h / 2), (-w - t / 2, 0, 0)),
                 ((w, t / 2, h / 2), (0, w + t / 2, 0)), ((w, t / 2, h / 2), (0, -w - t / 2, 0))]
        body = self._static_boxes(boxes, color, [xy[0], xy[1], c.table_top + h / 2])
        item = Item(self._name("container"), "container", color, body)
        self.items[item.name] = item
        return item

    def add_sorter(self, color: str, xy, slot_shapes: list[str]) -> Item:
        """A hollow box whose lid has one square opening per slot, in a row along y. Each opening shows its
        shape as a dark silhouette at lid level (visual only, so anything that fits the square falls
        through), which is what the camera sees of a shaped hole."""
        c = self.cfg
        n, t, hole, pitch, h = len(slot_shapes), 0.008, c.sorter_hole / 2, c.sorter_pitch, c.sorter_height
        half_x, half_y = hole + 0.02, pitch * n / 2
        ys = [(-half_y + pitch / 2 + i * pitch) for i in range(n)]
        lid_z = h / 2 - t / 2
        boxes = [((half_x, t / 2, h / 2), (0, -half_y + t / 2, 0)), ((half_x, t / 2, h / 2), (0, half_y - t / 2, 0)),
                 ((t / 2, half_y, h / 2), (half_x - t / 2, 0, 0)), ((t / 2, half_y, h / 2), (-half_x + t / 2, 0, 0))]
        strip = (half_x - hole) / 2
        boxes += [((strip, half_y, t / 2), (hole + strip, 0, lid_z)), ((strip, half_y, t / 2), (-hole - strip, 0, lid_z))]
        edges = [-half_y] + [e for y in ys for e in (y - hole, y + hole)] + [half_y]
        for lo, hi in zip(edges[0::2], edges[1::2]):           # lid between the openings
            boxes.append(((hole, (hi - lo) / 2, t / 2), (0, (lo + hi) / 2, lid_z)))
        for y0, y1 in zip(ys, ys[1:]):                          # compartment dividers
            boxes.append(((half_x, t / 2, h / 2 - t), (0, (y0 + y1) / 2, -t)))
        centre = [xy[0], xy[1], c.table_top + h / 2]
        body = self._static_boxes(boxes, color, centre)
        for shape, y in zip(slot_shapes, ys):
            self._paint_slot(shape, [centre[0], centre[1] + y, c.table_top + h + 0.0006])
        item = Item(self._name("shape sorter"), "shape sorter", color, body, slots=list(slot_shapes))
        self.items[item.name] = item
        return item

    def _paint_slot(self, shape: str, position) -> None:
        spec = SHAPES[shape]
        ext = extent(spec)
        half = [float(ext[0]) / 2, float(ext[1]) / 2, 0.0005]
        dark = [0.08, 0.08, 0.08, 1.0]
        if spec.kind == "cylinder":
            vis = self.p.createVisualShape(self.p.GEOM_CYLINDER, radius=half[0], length=0.001, rgbaColor=dark)
        elif spec.kind == "box" or spec.lying:   # a lying prism seen from above is a rectangle
            vis = self.p.createVisualShape(self.p.GEOM_BOX, halfExtents=half, rgbaColor=dark)
        else:
            verts, idx = extrude(spec.polygon, 0.001)
            vis = self.p.createVisualShape(self.p.GEOM_MESH, vertices=verts.tolist(), indices=idx, rgbaColor=dark)
        self.p.createMultiBody(0, -1, vis, list(position))

    def add_wipe_area(self, color: str, xy) -> Item:
        """A dirty patch drawn as cells (visual only): a cell a held sponge slides over turns clean."""
        c = self.cfg
        n, cell = c.area_cells, c.area_size / c.area_cells
        half = [cell / 2 - 0.001, cell / 2 - 0.001, 0.0005]
        vis = self.p.createVisualShape(self.p.GEOM_BOX, halfExtents=half, rgbaColor=rgba(color))
        offsets = [((i - (n - 1) / 2) * cell, (j - (n - 1) / 2) * cell) for i in range(n) for j in range(n)]
        centre = np.array([xy[0], xy[1], c.table_top + 0.0005])
        cells = [self.p.createMultiBody(0, -1, vis, [centre[0] + dx, centre[1] + dy, centre[2]])
                 for dx, dy in offsets]
        item = Item(self._name("area"), "area", color, cells[0], coverage=np.zeros((n, n), dtype=bool),
                    cells=cells, anchor=centre)
        self.items[item.name] = item
        return item

    def settle(self, steps: int = 120) -> None:
        for _ in range(steps):
            self.p.stepSimulation()

    # ------------------------------------------------------------------ sampling
    def sample_xy(self, rng: np.random.Generator, clearance: float, taken: list[tuple[np.ndarray, float]],
                  margin: float = 0.0) -> np.ndarray:
        """A table position at least ``clearance`` + the other footprint away from every taken one."""
        c = self.cfg
        base = np.asarray(self.panda.cfg.base_position[:2])
        for _ in range(500):
            xy = rng.uniform([c.workspace_x[0] + margin, c.workspace_y[0] + margin],
                             [c.workspace_x[1] - margin, c.workspace_y[1] - margin])
            r = float(np.linalg.norm(xy - base))
            if not c.reach[0] <= r <= c.reach[1] - margin:
                continue
            if all(np.linalg.norm(xy - q) >= clearance + rq for q, rq in taken):
                taken.append((xy, clearance))
                return xy
        raise RuntimeError("no free table position (the episode generator asked for too much)")

    # ------------------------------------------------------------------ state
    def pose(self, item: Item) -> tuple[np.ndarray, np.ndarray]:
        if item.anchor is not None:
            return item.anchor.copy(), np.array([0.0, 0.0, 0.0, 1.0])
        pos, orn = self.p.getBasePositionAndOrientation(item.body)
        return np.asarray(pos), np.asarray(orn)

    def yaw_deg(self, item: Item) -> float:
        return math.degrees(self.p.getEulerFromQuaternion(self.pose(item)[1])[2])

    def upright(self, item: Item) -> bool:
        roll, pitch, _ = self.p.getEulerFromQuaternion(self.pose(item)[1])
        return abs(roll) < 0.3 and abs(pitch) < 0.3

    def held(self) -> Item | None:
        """The object between both closed fingers, if any."""
        if self.panda.gripper_open:
            return None
        for item in self.items.values():
            if item.type not in FIXTURE and self.panda.touching(item.body):
                return item
        return None

    def rendered_color(self, item: Item) -> str:
        """The colour as the visual description's stage (i) reads it: the body's RGBA, classified."""
        data = self.p.getVisualShapeData(item.body)
        return classify_color(data[0][7][:3]) if data else classify_color(None)

    def object_states(self) -> list[ObjectState]:
        """Every item, ordered by Y ascending as the prompt's additional_info says."""
        states = []
        for item in self.items.values():
            pos, orn = self.pose(item)
            states.append(ObjectState(name=item.name, type=item.type, color=item.color,
                                      position=tuple(float(v) for v in pos),
                                      orientation=tuple(float(v) for v in orn),
                                      grid=tuple(int(v) for v in world_to_grid(pos))))
        return sorted(states, key=lambda s: s.position[1])

    # ------------------------------------------------------------------ task predicates on physics
    def in_container(self, item: Item, container: Item) -> bool:
        c = self.cfg
        return self.held() is not item and checkers.in_container(
            self.pose(item)[0], self.pose(container)[0], c.container_inner / 2, c.container_wall)

    def stacked(self, top: Item, base: Item) -> bool:
        return (self.held() is not top and self.upright(top) and self.upright(base)
                and checkers.stacked(self.pose(top)[0], top.height, self.pose(base)[0], base.height))

    def slot_centre(self, sorter: Item, shape: str) -> np.ndarray:
        c = self.cfg
        i = sorter.slots.index(shape)
        n = len(sorter.slots)
        centre = self.pose(sorter)[0]
        return centre + np.array([0.0, -c.sorter_pitch * n / 2 + c.sorter_pitch / 2 + i * c.sorter_pitch,
                                  c.sorter_height / 2])

    def in_sorter_slot(self, item: Item, sorter: Item) -> bool:
        """In the compartment under the opening that has the item's own shape."""
        if item.type not in sorter.slots or self.held() is item:
            return False
        c = self.cfg
        return checkers.in_sorter_slot(self.pose(item)[0], self.slot_centre(sorter, item.type),
                                       c.sorter_hole / 2, c.table_top)

    def sample_wiping(self) -> None:
        """Mark the wipe-area cells under a held sponge that touches the table (runs during motion)."""
        held = self.held()
        if held is None or held.type != "sponge":
            return
        pos, _ = self.pose(held)
        sponge = SHAPES["sponge"]
        for area in self.items.values():
            if area.coverage is None:
                continue
            before = area.coverage.copy()
            checkers.update_coverage(area.coverage, self.pose(area)[0], self.cfg.area_size, pos,
                                     math.radians(self.yaw_deg(held)), np.asarray(sponge.size),
                                     self.cfg.table_top)
            for k in np.flatnonzero(area.coverage.ravel() & ~before.ravel()):
                self.p.changeVisualShape(area.cells[int(k)], -1, rgbaColor=TABLE_RGBA)

    def wiped(self, area: Item) -> bool:
        return checkers.wiped(area.coverage, self.cfg.wiped_fraction)


def color_distance_ok(a: str, b: str, minimum: float = 0.45) -> bool:
    """Two colours a viewer (and the nearest-colour classifier) can tell apart."""
    return float(np.linalg.norm(np.subtract(COLOR_RGB[a], COLOR_RGB[b]))) >= minimum

