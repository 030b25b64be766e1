"""Where a 7-D action sends the arm: the contract's grid and angle units mapped onto the robot's goal
frame, and the safety box a goal must lie in before anything is sent.

The grid is the contract's (EmbodiedBench's scene bounds in 1 cm bins, era_ros.contract.action_space), so
a model trained in simulation writes the same numbers for the same place. `origin` is where the contract's
world origin lies in the robot's goal frame; the box is the arm's own limit, usually smaller than the grid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from era_ros.contract.action_space import GRIPPER_OPEN, angle_to_deg, grid_to_world, world_to_grid


@dataclass(frozen=True)
class Goal:
    """An end-effector goal in the robot's goal frame."""

    position: tuple[float, float, float]              # metres
    orientation: tuple[float, float, float, float]    # quaternion x, y, z, w
    gripper_open: bool


@dataclass(frozen=True)
class Workspace:
    origin: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata={
        "help": "where the contract's world origin lies in the goal frame (metres): goal = grid position + origin"})
    bounds_min: tuple[float, float, float] = field(default=(-0.3, -0.5, 0.6), metadata={
        "help": "the arm's safe box in the goal frame, lower corner (metres); goals outside are refused"})
    bounds_max: tuple[float, float, float] = field(default=(0.7, 0.5, 1.6), metadata={
        "help": "the arm's safe box in the goal frame, upper corner (metres)"})

    def __post_init__(self):
        if any(lo >= hi for lo, hi in zip(self.bounds_min, self.bounds_max)):
            raise ValueError(f"workspace bounds must satisfy min < max per axis, got {self.bounds_min} / {self.bounds_max}")

    def goal(self, vector) -> Goal:
        """An action already checked by the contract (era_ros.contract.driver.action_violation)."""
        v = [int(x) for x in vector]
        position = tuple(float(p) for p in grid_to_world(v[:3]) + np.asarray(self.origin))
        roll, pitch, yaw = (math.radians(float(a)) for a in angle_to_deg(v[3:6]))
        return Goal(position, quaternion_xyz(roll, pitch, yaw), v[6] == GRIPPER_OPEN)

    def violation(self, goal: Goal) -> str | None:
        """Why the arm must not be sent to this goal, or None."""
        for axis, p, lo, hi in zip("xyz", goal.position, self.bounds_min, self.bounds_max):
            if not lo <= p <= hi:
                return (f"the goal {axis}={p:.3f} m is outside the arm's workspace [{lo:g}, {hi:g}] m; "
                        "nothing was sent to the arm")
        return None

    def to_contract(self, position) -> tuple[float, float, float]:
        """A position in the goal frame -> the contract's world frame."""
        return tuple(float(p) for p in np.asarray(position, dtype=float) - np.asarray(self.origin))

    def grid(self, position) -> tuple[int, int, int]:
        return tuple(int(i) for i in world_to_grid(self.to_contract(position)))


def quaternion_xyz(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Fixed-axis x-y-z rotation (the contract's angle convention, as pybullet's getQuaternionFromEuler)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)
