"""Pybullet shapes that both scenes build the same way."""
from __future__ import annotations


def box_compound(p, boxes, rgba) -> tuple[int, int]:
    """Collision and visual shape of boxes [(half_extents, offset)] in one colour.

    Fixtures made of panels (a cabinet's carcass, a drawer's tray, a container, the shape sorter) are one
    compound shape each, so that every fixture is a single body (or link) with the frame its scene reports.
    """
    halves = [list(h) for h, _ in boxes]
    offsets = [list(o) for _, o in boxes]
    col = p.createCollisionShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=halves,
                                      collisionFramePositions=offsets)
    vis = p.createVisualShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=halves,
                                   visualFramePositions=offsets, rgbaColors=[list(rgba)] * len(boxes))
    return col, vis
