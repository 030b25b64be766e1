"""The object shapes of EB-Manipulation (cube, star, cylinder, moon, triangular prism, sponge) as pybullet
bodies.

Stars, moons and prisms are 2-D polygons extruded to meshes: the visual is the exact mesh (in memory, which
the TINY renderer draws), the collision shape its convex hull (Bullet needs convex pieces for dynamic
bodies; the hull of a star is a pentagon, of a moon a disc segment). Each shape also says how a parallel
gripper should hold it (``grasp_offset_deg``) and how often its footprint repeats (``symmetry_deg``), which
is all the expert needs to pick a wrist yaw.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from era_ros.agent_framework.visual_description import COLOR_RGB

HOLD_FRICTION = 1.0
OBJECT_MASS = 0.05


@dataclass(frozen=True)
class ShapeSpec:
    name: str = field(metadata={"help": "object type as the agent reads it (visual description, instructions)"})
    kind: str = field(metadata={"help": "'box', 'cylinder' or 'mesh' (extruded polygon)"})
    size: tuple[float, float, float] = field(metadata={"help": "bounding box x, y, z (m) in the body frame"})
    grasp_offset_deg: float = field(default=0.0, metadata={
        "help": "body yaw + this = wrist yaw that closes the fingers across the narrowest parallel faces"})
    symmetry_deg: float = field(default=360.0, metadata={"help": "footprint repeats under this yaw"})
    polygon: tuple[tuple[float, float], ...] = field(default=(), metadata={"help": "mesh outline (CCW, m)"})
    lying: bool = field(default=False, metadata={"help": "polygon in the x-z plane, extruded along y"})


def star_polygon(r_out: float = 0.026, r_in: float = 0.012, points: int = 5) -> tuple:
    return tuple((r * math.cos(a), r * math.sin(a))
                 for i in range(2 * points)
                 for r, a in [((r_out if i % 2 == 0 else r_in), math.pi / 2 + i * math.pi / points)])


def moon_polygon(r: float = 0.025, steps: int = 14) -> tuple:
    """Crescent opening towards +x: an outer arc and an inner arc of a shifted, smaller circle."""
    outer = [(r * math.cos(a), r * math.sin(a)) for a in np.linspace(math.pi / 4, 7 * math.pi / 4, steps)]
    ri, cx = 0.8 * r, 0.55 * r
    inner = [(cx + ri * math.cos(a), ri * math.sin(a)) for a in np.linspace(1.35 * math.pi, 0.65 * math.pi, steps)]
    return tuple((float(x), float(y)) for x, y in outer + inner)


def triangle_polygon(side: float = 0.04) -> tuple:
    h = side * math.sqrt(3) / 2
    return ((-side / 2, -h / 3), (side / 2, -h / 3), (0.0, 2 * h / 3))


SHAPES: dict[str, ShapeSpec] = {s.name: s for s in (
    ShapeSpec("cube", "box", (0.04, 0.04, 0.04), symmetry_deg=90.0),
    ShapeSpec("cylinder", "cylinder", (0.04, 0.04, 0.04), symmetry_deg=1.0),   # any yaw holds it
    ShapeSpec("star", "mesh", (0.0, 0.0, 0.03), symmetry_deg=72.0, polygon=star_polygon()),
    ShapeSpec("moon", "mesh", (0.0, 0.0, 0.03), grasp_offset_deg=90.0, polygon=moon_polygon()),
    # A prism lying on a rectangular face: the fingers hold its two parallel triangular ends.
    ShapeSpec("triangular prism", "mesh", (0.0, 0.045, 0.0), symmetry_deg=180.0, polygon=triangle_polygon(),
              lying=True),
    ShapeSpec("sponge", "box", (0.08, 0.05, 0.03), symmetry_deg=180.0),
)}
PLAIN_SHAPES = ("cube", "cylinder", "star", "moon", "triangular prism")


def extrude(polygon, depth: float, lying: bool = False) -> tuple[np.ndarray, list[int]]:
    """Closed triangle mesh of a polygon extruded by ``depth``, centred on its bounding box.

    The polygon must be star-shaped about its vertex mean (all of ours are), so caps are fans from it.
    """
    pts = np.asarray(polygon, dtype=float)
    n = len(pts)
    centre = pts.mean(axis=0)
    ring = np.concatenate([pts, centre[None]], axis=0)
    bottom = np.c_[ring, np.full(n + 1, -depth / 2)]
    top = np.c_[ring, np.full(n + 1, depth / 2)]
    verts = np.concatenate([bottom, top], axis=0)
    cb, ct = n, 2 * n + 1
    idx: list[int] = []
    for i in range(n):
        j = (i + 1) % n
        idx += [cb, j, i, ct, n + 1 + i, n + 1 + j]              # caps
        idx += [i, j, n + 1 + j, i, n + 1 + j, n + 1 + i]        # side
    if lying:   # polygon plane x-y -> x-z, extrusion z -> y (rotation about x by +90 degrees)
        verts = np.c_[verts[:, 0], -verts[:, 2], verts[:, 1]]
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    return verts - (lo + hi) / 2, idx


def extent(spec: ShapeSpec) -> np.ndarray:
    """Bounding box (x, y, z) of the body in its own frame."""
    if spec.kind != "mesh":
        return np.asarray(spec.size)
    depth = spec.size[1] if spec.lying else spec.size[2]
    verts, _ = extrude(spec.polygon, depth, spec.lying)
    return verts.max(axis=0) - verts.min(axis=0)


def rgba(color: str) -> list[float]:
    return [*COLOR_RGB[color], 1.0]


def create_body(p, spec: ShapeSpec, color: str, position, yaw: float, mass: float = OBJECT_MASS) -> int:
    """A dynamic body of the shape, resting frame at ``position`` (its bounding-box centre)."""
    colour = rgba(color)
    if spec.kind == "box":
        half = [s / 2 for s in spec.size]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=colour)
    elif spec.kind == "cylinder":
        r, h = spec.size[0] / 2, spec.size[2]
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=h)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=r, length=h, rgbaColor=colour)
    else:
        depth = spec.size[1] if spec.lying else spec.size[2]
        verts, idx = extrude(spec.polygon, depth, spec.lying)
        col = p.createCollisionShape(p.GEOM_MESH, vertices=verts.tolist())
        vis = p.createVisualShape(p.GEOM_MESH, vertices=verts.tolist(), indices=idx, rgbaColor=colour)
    body = p.createMultiBody(mass, col, vis, list(position), p.getQuaternionFromEuler([0.0, 0.0, yaw]))
    p.changeDynamics(body, -1, lateralFriction=HOLD_FRICTION, spinningFriction=0.001, rollingFriction=0.0001)
    return body


def grasp_yaw_deg(spec: ShapeSpec, body_yaw_deg: float) -> float:
    """Wrist yaw (degrees, world) closest to 0 that closes the fingers across the shape's grip faces.

    A parallel gripper looks the same after 180 degrees, so only yaw modulo gcd(symmetry, 180) matters.
    """
    base = body_yaw_deg + spec.grasp_offset_deg
    period = math.gcd(int(round(spec.symmetry_deg)), 180)
    return float((base + period / 2) % period - period / 2)
