"""The Franka Panda arm executing EB-Manipulation's absolute end-effector poses.

ABS_EE_POSE_PLAN_WORLD_FRAME in EmbodiedBench plans a path to the commanded pose and runs it to the end,
then actuates the gripper. Here: an accurate IK solution (null-space solve near a rest posture, then
re-seeded plain solves, far more accurate than one solve: shared/notes/PLATFORM.md), joint position
control until the hand settles, then the gripper. Unreachable poses are refused before anything moves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet_data

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
EE_LINK = 11                     # panda_grasptarget, between the fingertips
LOWER = (-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671)
UPPER = (2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671)
REST = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, math.pi / 4)
ARM_FORCES = (87.0,) * 4 + (12.0,) * 3
FINGER_OPEN = 0.04               # per finger (m): 8 cm between the pads


@dataclass(frozen=True)
class PandaConfig:
    base_position: tuple[float, float, float] = field(default=(-0.3, 0.0, 0.752), metadata={
        "help": "robot base in the world (EmbodiedBench: at the table edge, on the table top)"})
    finger_friction: float = field(default=1.5, metadata={"help": "finger pad friction (held 10/10 in PLATFORM.md)"})
    grip_force: float = field(default=40.0, metadata={"help": "finger position-motor force (N)"})
    close_steps: int = field(default=120, metadata={"help": "physics steps to close the gripper"})
    open_steps: int = field(default=60, metadata={"help": "physics steps to open the gripper"})
    move_steps: int = field(default=720, metadata={"help": "most physics steps one arm motion may take"})
    position_tolerance: float = field(default=0.004, metadata={"help": "hand settled: position error (m)"})
    angle_tolerance: float = field(default=0.05, metadata={"help": "hand settled: orientation error (rad)"})
    reach_tolerance: float = field(default=0.015, metadata={
        "help": "IK error (m) above which a pose counts as unreachable and the action is refused"})
    ik_refinements: int = field(default=4, metadata={"help": "re-seeded IK solves after the null-space one"})
    waypoint_spacing: float = field(default=0.05, metadata={"help": "straight-line path resolution (m)"})
    waypoint_steps: int = field(default=120, metadata={"help": "most physics steps spent per waypoint"})


def slerp(q0, q1, t: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions (x, y, z, w) along the shorter arc."""
    a, b = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    dot = float(np.dot(a, b))
    if dot < 0:
        b, dot = -b, -dot
    if dot > 0.9995:
        q = a + t * (b - a)
    else:
        theta = math.acos(dot)
        q = (math.sin((1 - t) * theta) * a + math.sin(t * theta) * b) / math.sin(theta)
    return q / np.linalg.norm(q)


class Panda:
    def __init__(self, p, config: PandaConfig = PandaConfig()):
        self.p, self.cfg = p, config
        p.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.body = p.loadURDF("franka_panda/panda.urdf", list(config.base_position), useFixedBase=True,
                               flags=p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT)
        for j, q in zip(ARM_JOINTS, REST):
            p.resetJointState(self.body, j, q)
        for j in FINGER_JOINTS:
            p.resetJointState(self.body, j, FINGER_OPEN)
            p.changeDynamics(self.body, j, lateralFriction=config.finger_friction, spinningFriction=0.001,
                             frictionAnchor=True)
        # Couple the fingers so they close symmetrically (as pybullet's own panda grasp example).
        gear = p.createConstraint(self.body, 9, self.body, 10, p.JOINT_GEAR, [1, 0, 0], [0, 0, 0], [0, 0, 0])
        p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50)
        self.gripper_open = True
        self._hold(REST)
        self._set_fingers(FINGER_OPEN)

    # ------------------------------------------------------------------ state
    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.p.getLinkState(self.body, EE_LINK, computeForwardKinematics=True)
        return np.asarray(s[4]), np.asarray(s[5])

    # ------------------------------------------------------------------ commands
    def solve(self, position, orientation) -> tuple[list[float], float]:
        """IK joint targets for the pose and the position error they reach. Joints are moved while
        refining and put back exactly (position and velocity) before returning."""
        p = self.p
        ranges = [u - l for u, l in zip(UPPER, LOWER)]
        q = p.calculateInverseKinematics(self.body, EE_LINK, list(position), list(orientation),
                                         list(LOWER) + [0.0, 0.0], list(UPPER) + [0.04, 0.04],
                                         ranges + [0.04, 0.04], list(REST) + [FINGER_OPEN] * 2,
                                         maxNumIterations=100, residualThreshold=1e-6)[:7]
        saved = p.getJointStates(self.body, list(ARM_JOINTS))
        error = math.inf
        for attempt in range(self.cfg.ik_refinements + 1):
            q = np.clip(q, LOWER, UPPER)
            for j in ARM_JOINTS:
                p.resetJointState(self.body, j, float(q[j]))
            error = float(np.linalg.norm(self.ee_pose()[0] - np.asarray(position)))
            if error < 2e-4 or attempt == self.cfg.ik_refinements:
                break
            q = p.calculateInverseKinematics(self.body, EE_LINK, list(position), list(orientation),
                                             maxNumIterations=100, residualThreshold=1e-6)[:7]
        for j, s in zip(ARM_JOINTS, saved):
            p.resetJointState(self.body, j, s[0], s[1])
        return [float(v) for v in q], error

    def move_to(self, position, orientation, on_step=None) -> bool:
        """Follow a straight line (position lerp, orientation slerp) to the pose, then settle there;
        True when the hand came to rest at it. A straight path is what keeps the hand from sweeping
        through objects on the way, as a motion planner would. ``on_step`` runs every 10 physics
        steps (the wipe checker samples the sponge there)."""
        start_pos, start_orn = self.ee_pose()
        target = np.asarray(position, dtype=float)
        n = max(1, int(np.ceil(np.linalg.norm(target - start_pos) / self.cfg.waypoint_spacing)))
        for i in range(1, n):
            t = i / n
            way_pos = start_pos + t * (target - start_pos)
            joints, _ = self.solve(way_pos, slerp(start_orn, orientation, t))
            self._drive(joints, lambda pos, orn: np.linalg.norm(pos - way_pos) < 0.01,
                        self.cfg.waypoint_steps, on_step)
        joints, _ = self.solve(target, orientation)

        def settled(pos, orn):
            angle = 2 * math.acos(min(1.0, abs(float(np.dot(orn, orientation)))))
            speed = max(abs(s[1]) for s in self.p.getJointStates(self.body, list(ARM_JOINTS)))
            return (np.linalg.norm(pos - target) < self.cfg.position_tolerance
                    and angle < self.cfg.angle_tolerance and speed < 0.05)
        return self._drive(joints, settled, self.cfg.move_steps, on_step)

    def _drive(self, joints, arrived, max_steps: int, on_step) -> bool:
        self._hold(joints)
        for k in range(1, max_steps + 1):
            self.p.stepSimulation()
            if k % 10:
                continue
            if on_step is not None:
                on_step()
            if arrived(*self.ee_pose()):
                return True
        return False

    def set_gripper(self, open_: bool, on_step=None) -> None:
        if open_ == self.gripper_open:
            return
        self.gripper_open = open_
        self._set_fingers(FINGER_OPEN if open_ else 0.0)
        for k in range(1, (self.cfg.open_steps if open_ else self.cfg.close_steps) + 1):
            self.p.stepSimulation()
            if on_step is not None and k % 10 == 0:
                on_step()

    def touching(self, body: int) -> bool:
        """Both fingers in contact with ``body``: our definition of holding it."""
        return all(self.p.getContactPoints(self.body, body, linkIndexA=f) for f in FINGER_JOINTS)

    def _hold(self, joints) -> None:
        self.p.setJointMotorControlArray(self.body, list(ARM_JOINTS), self.p.POSITION_CONTROL,
                                         targetPositions=list(joints), forces=list(ARM_FORCES),
                                         positionGains=[0.05] * 7)

    def _set_fingers(self, width: float) -> None:
        self.p.setJointMotorControlArray(self.body, list(FINGER_JOINTS), self.p.POSITION_CONTROL,
                                         targetPositions=[width] * 2, forces=[self.cfg.grip_force] * 2)
