"""The EB-ALFRED-like household scene in pybullet: fixtures with real joints (revolute doors on the fridge,
microwave and cabinets, a prismatic drawer), surfaces, a sink with a faucet, a desk lamp, pickable
objects, and an abstract robot.

What is abstracted, and why: navigation ("find" puts the robot in front of the thing's place) and
grasping (the held object is pinned to the hand by a fixed constraint and stops colliding). Everything
the goals are judged on is physical: where objects rest (after they are let go and settle), and how far
a door or drawer joint is open.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim_node.bodies import box_compound
from sim_node.high_level.catalog import FIXTURES, LAYOUT, OBJECTS, FixtureType, ObjectType

WALL = 0.02          # panel thickness of carcasses (m)
FLOOR_RGBA = [0.75, 0.72, 0.66, 1.0]
WALL_RGBA = [0.93, 0.9, 0.84, 1.0]
ROBOT_RGBA = [0.55, 0.58, 0.62, 1.0]


@dataclass(frozen=True)
class HouseConfig:
    door_open_angle: float = field(default=1.45, metadata={"help": "revolute door opening (rad)"})
    drawer_travel: float = field(default=0.3, metadata={"help": "prismatic drawer opening (m)"})
    joint_force: float = field(default=60.0, metadata={"help": "door / drawer motor force (N or Nm)"})
    joint_speed: float = field(default=1.2, metadata={"help": "door (rad/s) and drawer (x0.25 m/s) speed"})
    settle_steps: int = field(default=90, metadata={"help": "physics steps after putting an object down"})
    drop_steps: int = field(default=240, metadata={"help": "physics steps after a drop (a 1 m fall takes 0.45 s)"})
    standoff: float = field(default=0.75, metadata={"help": "robot distance in front of a place (m)"})
    hand_reach: float = field(default=0.45, metadata={"help": "held object ahead of the robot (m)"})
    hand_height: float = field(default=1.05, metadata={"help": "held object height (m)"})
    spot_spacing: float = field(default=0.04, metadata={"help": "grid of candidate put-down spots (m)"})
    camera_fov: float = field(default=62.0, metadata={"help": "egocentric camera field of view (deg)"})
    camera_height: float = field(default=1.5, metadata={"help": "egocentric camera height (m)"})


@dataclass
class Thing:
    """A fixture or object instance, named as ALFRED names instances (Cabinet, Cabinet_2, ...)."""

    name: str
    type: str
    body: int
    fixture: FixtureType | None = None
    object: ObjectType | None = None
    interior: tuple[np.ndarray, np.ndarray] | None = None   # receptacle: (centre, half extents), local
    interior_link: int = -1                                  # -1: base frame; 0: the drawer's link
    joint_open: float = 0.0                                  # openable: joint position when open
    position: np.ndarray | None = None                       # placement in the layout
    yaw: float = 0.0

    @property
    def is_receptacle(self) -> bool:
        return self.interior is not None

    @property
    def openable(self) -> bool:
        return self.fixture is not None and self.fixture.openable

    @property
    def toggleable(self) -> bool:
        return self.fixture is not None and self.fixture.toggleable

    @property
    def pickable(self) -> bool:
        return self.object is not None

    @property
    def sliceable(self) -> bool:
        return self.object is not None and self.object.sliceable


class HouseScene:
    def __init__(self, p, config: HouseConfig = HouseConfig()):
        self.p, self.cfg = p, config
        self.things: dict[str, Thing] = {}
        half = [4.0, 3.0, 0.01]
        p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=half),
                          p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=FLOOR_RGBA), [0, 0, -0.01])
        for centre, wall_half in (([0, 2.95, 1.25], [4.0, 0.05, 1.25]), ([0, -2.95, 1.25], [4.0, 0.05, 1.25]),
                                  ([3.95, 0, 1.25], [0.05, 3.0, 1.25]), ([-3.95, 0, 1.25], [0.05, 3.0, 1.25])):
            p.createMultiBody(0, -1, p.createVisualShape(p.GEOM_BOX, halfExtents=wall_half, rgbaColor=WALL_RGBA), centre)
        self.held: str = ""
        self._grips: list[int] = []                   # fixed constraints pinning the held things
        self._carried: list[tuple[str, np.ndarray]] = []   # (thing, offset from the hand)
        self.toggled: dict[str, bool] = {}
        self.states: dict[str, set[str]] = {"isSliced": set(), "isClean": set(), "isHot": set(), "isCool": set()}
        self.robot_place = ""          # the place the robot stands at ('' = middle of the room)
        self.robot_target = ""         # what the last find was for (the put-down receptacle)
        self.robot_xy = np.zeros(2)
        self.robot_yaw = math.pi / 2
        self.focus = np.array([0.0, 2.0, 0.9])
        self._glows: dict[str, tuple[int, list[float]]] = {}   # toggle visual: name -> (body, where it shows)
        self.robot = self._make_robot()

    # ------------------------------------------------------------------ building
    def add_fixture(self, name: str, type_: str) -> Thing:
        ft = FIXTURES[type_]
        x, y, yaw_deg = LAYOUT[name]
        yaw = math.radians(yaw_deg)
        origin = np.array([x, y, ft.elevation])
        orn = self.p.getQuaternionFromEuler([0, 0, yaw])
        w, d, h = (s / 2 for s in ft.size)
        thing = Thing(name, type_, -1, fixture=ft, position=origin, yaw=yaw)
        carcass = [((w, d, WALL / 2), (0, 0, WALL / 2)), ((w, d, WALL / 2), (0, 0, 2 * h - WALL / 2)),
                   ((WALL / 2, d, h), (-w + WALL / 2, 0, h)), ((WALL / 2, d, h), (w - WALL / 2, 0, h)),
                   ((w, WALL / 2, h), (0, d - WALL / 2, h))]
        if ft.kind == "surface":
            legs = [((0.03, 0.03, h - 0.02), (sx * (w - 0.05), sy * (d - 0.05), h - 0.02))
                    for sx in (-1, 1) for sy in (-1, 1)]
            col, vis = box_compound(self.p, [((w, d, 0.02), (0, 0, 2 * h - 0.02))] + legs, ft.rgba)
            thing.body = self.p.createMultiBody(0, col, vis, list(origin), orn)
            thing.interior = (np.array([0, 0, 2 * h + 0.15]), np.array([w - 0.03, d - 0.03, 0.15]))
        elif ft.kind == "basin":
            depth = 0.15
            block = ((w, d, h - depth / 2), (0, 0, h - depth / 2))
            rim = [((w, 0.04, depth / 2), (0, sy * (d - 0.04), 2 * h - depth / 2)) for sy in (-1, 1)]
            rim += [((0.04, d, depth / 2), (sx * (w - 0.04), 0, 2 * h - depth / 2)) for sx in (-1, 1)]
            col, vis = box_compound(self.p, [block] + rim, ft.rgba)
            thing.body = self.p.createMultiBody(0, col, vis, list(origin), orn)
            thing.interior = (np.array([0, 0, 2 * h - depth / 2]), np.array([w - 0.08, d - 0.08, depth / 2]))
        elif ft.kind == "door":
            thing.body = self._door_box(origin, orn, ft, carcass)
            thing.interior = (np.array([0, WALL / 2, h]), np.array([w - WALL - 0.02, d - WALL - 0.04, h - WALL]))
            thing.joint_open = -self.cfg.door_open_angle      # the free edge swings out, towards -y
        elif ft.kind == "drawer":
            thing.body = self._drawer_chest(origin, orn, ft, carcass)
            thing.interior = (np.array([0, 0, WALL + 0.09]), np.array([w - 2 * WALL - 0.03, d - 2 * WALL - 0.03, 0.09]))
            thing.interior_link = 0
            thing.joint_open = self.cfg.drawer_travel
        else:
            thing.body = self._device(origin, orn, ft, name)
        if ft.openable:   # the door / drawer slides along its carcass: those two never collide
            self.p.setCollisionFilterPair(thing.body, thing.body, -1, 0, 0)
            self.p.setJointMotorControl2(thing.body, 0, self.p.POSITION_CONTROL, targetPosition=0.0,
                                         force=self.cfg.joint_force)
        if ft.toggleable:
            self.toggled[name] = False
        self.things[name] = thing
        return thing

    def _door_box(self, origin, orn, ft: FixtureType, carcass) -> int:
        w, d, h = (s / 2 for s in ft.size)
        col, vis = box_compound(self.p, carcass, ft.rgba)
        dw = w - 0.005
        door_half = [dw, WALL / 2, h - 0.025]      # clear of the floor / counter it stands on
        door_col = self.p.createCollisionShape(self.p.GEOM_BOX, halfExtents=door_half, collisionFramePosition=[dw, 0, 0])
        dark = [c * 0.8 for c in ft.rgba[:3]] + [1.0]
        door_vis = self.p.createVisualShapeArray(
            [self.p.GEOM_BOX, self.p.GEOM_BOX], halfExtents=[door_half, [0.015, 0.02, 0.08]],
            visualFramePositions=[[dw, 0, 0], [2 * dw - 0.06, -0.03, 0]], rgbaColors=[dark, [0.7, 0.7, 0.7, 1]])
        return self.p.createMultiBody(
            0, col, vis, list(origin), orn, linkMasses=[1.0], linkCollisionShapeIndices=[door_col],
            linkVisualShapeIndices=[door_vis], linkPositions=[[-w, -d - WALL / 2 - 0.002, h]],
            linkOrientations=[[0, 0, 0, 1]], linkInertialFramePositions=[[dw, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1]], linkParentIndices=[0],
            linkJointTypes=[self.p.JOINT_REVOLUTE], linkJointAxis=[[0, 0, 1]])

    def _drawer_chest(self, origin, orn, ft: FixtureType, carcass) -> int:
        w, d, h = (s / 2 for s in ft.size)
        col, vis = box_compound(self.p, carcass, ft.rgba)
        iw, idp, ih = w - WALL - 0.005, d - WALL / 2 - 0.005, 0.06
        tray = [((iw, idp, WALL / 2), (0, 0, WALL / 2)), ((iw, WALL / 2, ih), (0, idp - WALL / 2, ih)),
                ((WALL / 2, idp, ih), (-iw + WALL / 2, 0, ih)), ((WALL / 2, idp, ih), (iw - WALL / 2, 0, ih)),
                ((iw, WALL / 2, h - WALL - 0.02), (0, -idp - WALL / 2, h - WALL - 0.01)),
                ((0.06, 0.015, 0.015), (0, -idp - WALL - 0.015, h - 0.06))]
        tray_col, tray_vis = box_compound(self.p, tray, [c * 0.85 for c in ft.rgba[:3]] + [1.0])
        return self.p.createMultiBody(
            0, col, vis, list(origin), orn, linkMasses=[1.0], linkCollisionShapeIndices=[tray_col],
            linkVisualShapeIndices=[tray_vis], linkPositions=[[0, -WALL / 2, WALL + 0.008]],
            linkOrientations=[[0, 0, 0, 1]], linkInertialFramePositions=[[0, 0, 0.03]],
            linkInertialFrameOrientations=[[0, 0, 0, 1]], linkParentIndices=[0],
            linkJointTypes=[self.p.JOINT_PRISMATIC], linkJointAxis=[[0, -1, 0]])

    def _device(self, origin, orn, ft: FixtureType, name: str) -> int:
        """Faucet (a spout, with a water jet shown when on) or DeskLamp (a shade that lights up)."""
        w, d, h = (s / 2 for s in ft.size)
        if ft.name == "Faucet":
            parts = [((0.02, 0.02, h), (0, 0, h)), ((0.02, d, 0.02), (0, -d, 2 * h - 0.02))]
            glow_half, glow_at, glow_rgba = [0.012, 0.012, h - 0.05], [0, -2 * d + 0.02, h - 0.02], [0.3, 0.6, 1.0, 0.9]
        else:
            parts = [((w, d, 0.015), (0, 0, 0.015)), ((0.012, 0.012, h), (0, 0, h))]
            glow_half, glow_at, glow_rgba = [w * 0.8, d * 0.8, 0.06], [0, 0, 2 * h], [1.0, 0.95, 0.4, 1.0]
        col, vis = box_compound(self.p, parts, ft.rgba)
        body = self.p.createMultiBody(0, col, vis, list(origin), orn)
        if ft.name == "DeskLamp":   # the shade, dark while off
            shade = self.p.createVisualShape(self.p.GEOM_BOX, halfExtents=glow_half, rgbaColor=[0.25, 0.25, 0.2, 1])
            self.p.createMultiBody(0, -1, shade, self._local_to_world(origin, orn, glow_at), orn)
        glow = self.p.createVisualShape(self.p.GEOM_BOX, halfExtents=[g * 1.05 for g in glow_half], rgbaColor=glow_rgba)
        shown = self._local_to_world(origin, orn, glow_at)
        self._glows[name] = (self.p.createMultiBody(0, -1, glow, (shown - [0, 0, 10.0]).tolist(), orn), shown.tolist())
        return body

    def _local_to_world(self, origin, orn, local) -> np.ndarray:
        pos, _ = self.p.multiplyTransforms(list(origin), orn, list(local), [0, 0, 0, 1])
        return np.asarray(pos)

    def add_object(self, name: str, type_: str, receptacle: str, rng: np.random.Generator) -> Thing:
        """A new object at a free spot in ``receptacle``; RuntimeError (and nothing created) if none."""
        ot = OBJECTS[type_]
        thing = Thing(name, type_, -1, object=ot)
        if ot.receptacle:
            thing.interior = (np.array([0, 0, ot.size[2] / 2 + 0.07]),
                              np.array([ot.size[0] / 2 - 0.02, ot.size[1] / 2 - 0.02, 0.07]))
        spot = self.free_spot(thing, self.things[receptacle], first=int(rng.integers(1 << 16)))
        if spot is None:
            raise RuntimeError(f"no room for {name} in {receptacle}")
        half = [s / 2 for s in ot.size]
        col = self.p.createCollisionShape(self.p.GEOM_BOX, halfExtents=half)
        if ot.look == "sphere":
            vis = self.p.createVisualShape(self.p.GEOM_SPHERE, radius=min(half), rgbaColor=list(ot.rgba))
        elif ot.look == "cylinder":
            vis = self.p.createVisualShape(self.p.GEOM_CYLINDER, radius=half[0], length=ot.size[2],
                                           rgbaColor=list(ot.rgba))
        else:
            vis = self.p.createVisualShape(self.p.GEOM_BOX, halfExtents=half, rgbaColor=list(ot.rgba))
        thing.body = self.p.createMultiBody(0.2, col, vis, spot.tolist(),
                                            self.p.getQuaternionFromEuler([0, 0, float(rng.uniform(-0.4, 0.4))]))
        self.p.changeDynamics(thing.body, -1, lateralFriction=0.9, spinningFriction=0.01, rollingFriction=0.001)
        self.things[name] = thing
        return thing

    def _make_robot(self) -> int:
        """A visual-only stand-in for the robot (it never collides: navigation is abstract)."""
        vis = self.p.createVisualShapeArray([self.p.GEOM_CYLINDER, self.p.GEOM_BOX], radii=[0.18, 0], lengths=[1.1, 0],
                                            halfExtents=[[0, 0, 0], [0.12, 0.1, 0.08]],
                                            visualFramePositions=[[0, 0, 0.55], [0, 0, 1.2]],
                                            rgbaColors=[ROBOT_RGBA, ROBOT_RGBA])
        return self.p.createMultiBody(0, -1, vis, [0, 0, 0])

    def settle(self, steps: int | None = None) -> None:
        for _ in range(self.cfg.settle_steps if steps is None else steps):
            self.p.stepSimulation()

    # ------------------------------------------------------------------ geometry
    def interior_pose(self, r: Thing) -> tuple[np.ndarray, np.ndarray]:
        """World position and orientation of the receptacle frame its interior box is written in."""
        if r.interior_link >= 0:
            s = self.p.getLinkState(r.body, r.interior_link, computeForwardKinematics=True)
            return np.asarray(s[4]), np.asarray(s[5])
        pos, orn = self.p.getBasePositionAndOrientation(r.body)
        return np.asarray(pos), np.asarray(orn)

    def to_interior(self, r: Thing, point) -> np.ndarray:
        frame_pos, frame_orn = self.interior_pose(r)
        inv_pos, inv_orn = self.p.invertTransform(frame_pos.tolist(), frame_orn.tolist())
        local, _ = self.p.multiplyTransforms(inv_pos, inv_orn, list(point), [0, 0, 0, 1])
        return np.asarray(local)

    def position(self, t: Thing) -> np.ndarray:
        return np.asarray(self.p.getBasePositionAndOrientation(t.body)[0])

    def joint_position(self, t: Thing) -> float:
        return float(self.p.getJointState(t.body, 0)[0])

    def footprint(self, t: Thing) -> float:
        return float(np.hypot(*t.object.size[:2]) / 2)

    def fits(self, t: Thing, r: Thing) -> bool:
        """``t`` can lie in ``r`` at all (its footprint and height fit the interior box)."""
        _, half = r.interior
        return self.footprint(t) <= min(half[0], half[1]) and t.object.size[2] / 2 + 0.005 <= 2 * half[2]

    # ------------------------------------------------------------------ holding
    def hand_position(self) -> np.ndarray:
        ahead = np.array([math.cos(self.robot_yaw), math.sin(self.robot_yaw)])
        xy = self.robot_xy + ahead * self.cfg.hand_reach
        return np.array([xy[0], xy[1], self.cfg.hand_height])

    def grab(self, t: Thing, carried: list[Thing]) -> None:
        """Pin ``t`` (and what lies in it) to the hand; held things stop colliding while carried."""
        hand = self.hand_position()
        base = self.position(t)
        lift = hand - base
        self.held = t.name
        self._carried = [(c.name, self.position(c) - base) for c in [t] + carried]
        for name, offset in self._carried:
            c = self.things[name]
            self.p.setCollisionFilterGroupMask(c.body, -1, 0, 0)
            orn = self.p.getBasePositionAndOrientation(c.body)[1]
            self.p.resetBasePositionAndOrientation(c.body, (base + offset + lift).tolist(), orn)
            self.p.resetBaseVelocity(c.body, [0, 0, 0], [0, 0, 0])
            self._grips.append(self.p.createConstraint(c.body, -1, -1, -1, self.p.JOINT_FIXED, [0, 0, 0],
                                                       [0, 0, 0], (base + offset + lift).tolist(),
                                                       childFrameOrientation=orn))

    def move_held(self) -> None:
        """Follow the hand after the robot moved."""
        if not self.held:
            return
        hand = self.hand_position()
        for (name, offset), grip in zip(self._carried, self._grips):
            c = self.things[name]
            orn = self.p.getBasePositionAndOrientation(c.body)[1]
            self.p.resetBasePositionAndOrientation(c.body, (hand + offset).tolist(), orn)
            self.p.changeConstraint(grip, (hand + offset).tolist(), jointChildFrameOrientation=orn, maxForce=500)

    def release(self, at: np.ndarray | None) -> None:
        """Let go: at ``at`` (the held thing's new position, carried things keep their offsets), or where
        it is (a drop). Collisions come back and physics settles it."""
        for grip in self._grips:
            self.p.removeConstraint(grip)
        for name, offset in self._carried:
            c = self.things[name]
            if at is not None:
                orn = self.p.getBasePositionAndOrientation(c.body)[1]
                self.p.resetBasePositionAndOrientation(c.body, (at + offset).tolist(), orn)
            self.p.resetBaseVelocity(c.body, [0, 0, 0], [0, 0, 0])
            self.p.setCollisionFilterGroupMask(c.body, -1, 1, -1)
        self.held, self._grips, self._carried = "", [], []
        self.settle(self.cfg.settle_steps if at is not None else self.cfg.drop_steps)

    def free_spot(self, t: Thing, r: Thing, first: int = 0,
                  planned: list[tuple[np.ndarray, float]] = ()) -> np.ndarray | None:
        """A world position where ``t`` fits inside ``r`` without overlapping what is in it already (or
        ``planned``: (position, radius) of things about to be put there) or a fixture standing on it;
        candidates on a grid, the search starting at candidate ``first``."""
        centre, half = r.interior
        radius = self.footprint(t)
        step = self.cfg.spot_spacing
        nx, ny = int((half[0] - radius) // step), int((half[1] - radius) // step)
        if nx < 0 or ny < 0:
            return None
        spots = [(i * step, j * step) for i in range(-nx, nx + 1) for j in range(-ny, ny + 1)]
        others = [o for o in self.things.values() if o.pickable and o is not t and o.name != self.held
                  and self.inside(o, r)]
        frame_pos, frame_orn = self.interior_pose(r)
        floor = centre[2] - half[2]
        for k in range(len(spots)):
            sx, sy = spots[(first + k) % len(spots)]
            local = [centre[0] + sx, centre[1] + sy, floor + t.object.size[2] / 2 + 0.005]
            world, _ = self.p.multiplyTransforms(frame_pos.tolist(), frame_orn.tolist(), local, [0, 0, 0, 1])
            world = np.asarray(world)
            occupied = [(self.position(o), self.footprint(o)) for o in others] + list(planned)
            if any(np.linalg.norm(world[:2] - q[:2]) < radius + rq for q, rq in occupied):
                continue
            if any(self._blocks(f, world, radius) for f in self.things.values() if f.fixture and f is not r):
                continue
            return world
        return None

    def _blocks(self, fixture: Thing, point: np.ndarray, radius: float) -> bool:
        """The spot is under or next to a fixture standing on the receptacle (with room for a door to swing)."""
        lo, hi = self.p.getAABB(fixture.body)
        radius += fixture.fixture.size[0] / 2 if fixture.openable else 0.0
        return bool(lo[0] - radius < point[0] < hi[0] + radius and lo[1] - radius < point[1] < hi[1] + radius
                    and lo[2] < point[2] < hi[2])

    # ------------------------------------------------------------------ relations on the physics state
    def inside(self, t: Thing, r: Thing) -> bool:
        """``t`` lies in ``r``'s interior box (the predicate inReceptacle, before the held rule)."""
        if r.interior is None or t is r:
            return False
        centre, half = r.interior
        return bool(np.all(np.abs(self.to_interior(r, self.position(t)) - centre) <= half))

    def joint_is_open(self, r: Thing) -> bool:
        return abs(self.joint_position(r)) > 0.5 * abs(r.joint_open)

    def place_of(self, t: Thing) -> str:
        """Where the robot has to stand to reach ``t``: itself for a fixture, else the innermost fixture
        it lies in (smallest interior), or itself when it lies on the floor."""
        if t.fixture is not None:
            return t.name
        holders = [f for f in self.things.values() if f.fixture is not None and f.is_receptacle and self.inside(t, f)]
        if not holders:
            return t.name
        return min(holders, key=lambda f: float(np.prod(f.interior[1]))).name

    def container_of(self, t: Thing) -> Thing | None:
        """The innermost receptacle (movable ones included) ``t`` lies in."""
        holders = [r for r in self.things.values() if r.is_receptacle and r.name != self.held and self.inside(t, r)]
        return min(holders, key=lambda r: float(np.prod(r.interior[1]))) if holders else None

    # ------------------------------------------------------------------ the predicates' World, by name
    def in_receptacle(self, obj: str, receptacle: str) -> bool:
        """In the receptacle and not in the hand (a thing carried on a held plate stays on the plate)."""
        return obj != self.held and self.inside(self.things[obj], self.things[receptacle])

    def holding(self, obj: str) -> bool:
        return self.held == obj

    def is_open(self, receptacle: str) -> bool:
        r = self.things[receptacle]
        return r.openable and self.joint_is_open(r)

    def is_toggled(self, thing: str) -> bool:
        return self.toggled.get(thing, False)

    def has_state(self, obj: str, state: str) -> bool:
        return obj in self.states[state]

    def carried(self) -> list[str]:
        return [name for name, _ in self._carried]

    # ------------------------------------------------------------------ actuation
    def actuate(self, r: Thing, open_: bool) -> None:
        """Drive the door or drawer joint to open / closed and let it get there."""
        target = r.joint_open if open_ else 0.0
        speed = self.cfg.joint_speed * (0.25 if r.interior_link >= 0 else 1.0)
        self.p.setJointMotorControl2(r.body, 0, self.p.POSITION_CONTROL, targetPosition=target,
                                     force=self.cfg.joint_force, maxVelocity=speed)
        for _ in range(480):
            self.p.stepSimulation()
            if abs(self.joint_position(r) - target) < 0.01:
                break
        self.settle(30)

    def set_toggled(self, name: str, on: bool) -> None:
        """Switch a device; its glow (water jet, lit shade, lit microwave) shows while it is on."""
        self.toggled[name] = on
        if name not in self._glows:
            return
        body, (x, y, z) = self._glows[name]
        orn = self.p.getBasePositionAndOrientation(body)[1]
        self.p.resetBasePositionAndOrientation(body, [x, y, z if on else z - 10.0], orn)

    def go_to(self, place: str, focus: Thing) -> None:
        """Stand in front of ``place`` (a fixture, or a thing on the floor), facing ``focus``."""
        target = self.things[place]
        if target.fixture is not None:
            front = np.array([math.sin(target.yaw), -math.cos(target.yaw)])
            depth = target.fixture.size[1] / 2
            self.robot_xy = target.position[:2] + front * (depth + self.cfg.standoff)
        else:
            pos = self.position(target)[:2]
            away = -pos / max(float(np.linalg.norm(pos)), 1e-6)
            self.robot_xy = pos + away * self.cfg.standoff
        self.focus = self.position(focus) if focus.fixture is None else self._focus_of(focus)
        d = self.focus[:2] - self.robot_xy
        self.robot_yaw = math.atan2(d[1], d[0])
        self.p.resetBasePositionAndOrientation(self.robot, [self.robot_xy[0], self.robot_xy[1], 0],
                                               self.p.getQuaternionFromEuler([0, 0, self.robot_yaw]))
        self.move_held()

    def _focus_of(self, f: Thing) -> np.ndarray:
        if f.interior is None:
            return self.position(f) + np.array([0, 0, f.fixture.size[2] / 2])
        frame_pos, frame_orn = self.interior_pose(f)
        pos, _ = self.p.multiplyTransforms(frame_pos.tolist(), frame_orn.tolist(), f.interior[0].tolist(), [0, 0, 0, 1])
        return np.asarray(pos)

    def camera(self) -> tuple[list[float], list[float]]:
        ahead = np.array([math.cos(self.robot_yaw), math.sin(self.robot_yaw)])
        eye = [*(self.robot_xy + ahead * 0.2), self.cfg.camera_height]     # just ahead of the robot's head
        view = self.p.computeViewMatrix(eye, self.focus.tolist(), [0, 0, 1])
        proj = self.p.computeProjectionMatrixFOV(self.cfg.camera_fov, 1.0, 0.05, 12.0)
        return view, proj
