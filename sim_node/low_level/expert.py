"""Scripted EB-Manipulation expert: 7-D grid actions from the ground-truth poses, in the keypoint style of
the paper's raw trajectories (above the object, down and close, lift, above the target, down and open).

The plan is computed from the current state, goal by goal, skipping goals already met, so it can be asked
again after any deviation.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from era_ros.contract.action_space import GRIPPER_CLOSED, GRIPPER_OPEN, deg_to_angle, world_to_grid
from sim_node.low_level.scene import Item, Scene
from sim_node.low_level.shapes import SHAPES, grasp_yaw_deg
from sim_node.low_level.tasks import Goal

DOWN_ROLL, DOWN_PITCH = 0, 60       # gripper pointing down: roll -180 deg, pitch 0 deg (3-degree units)

Command = tuple[int, int, int, int, int, int, int]


@dataclass(frozen=True)
class ExpertConfig:
    approach: float = field(default=0.10, metadata={"help": "height above an object before descending (m)"})
    carry_height: float = field(default=0.17, metadata={
        "help": "hand height above the table while carrying (clears the sorter and a two-object stack)"})
    release_gap: float = field(default=0.012, metadata={"help": "object bottom above its support when let go (m)"})
    sorter_gap: float = field(default=0.02, metadata={"help": "object bottom above the sorter lid when let go (m)"})
    wipe_rows: tuple[float, float] = field(default=(-0.02, 0.03), metadata={
        "help": "stroke lines, x offsets from the area centre (m): the 8 cm sponge covers the 12 cm area"})
    wipe_reach: float = field(default=0.05, metadata={"help": "stroke ends, y offset from the area centre (m)"})


class Expert:
    def __init__(self, scene: Scene, goals: list[Goal], satisfied, config: ExpertConfig = ExpertConfig()):
        self.scene, self.goals, self.satisfied, self.cfg = scene, goals, satisfied, config
        self._placed: dict[str, np.ndarray] = {}   # where earlier goals of the plan leave objects

    def _position(self, item: Item) -> np.ndarray:
        return self._placed.get(item.name, self.scene.pose(item)[0])

    def plan(self) -> list[Command]:
        commands: list[Command] = []
        held = self.scene.held()
        ends_with_retreat = False
        for goal in self.goals:
            if self.satisfied(goal):
                continue
            ends_with_retreat = False
            subject = self.scene.items[goal.subject]
            if goal.kind == "wiped":
                sponge = next(i for i in self.scene.items.values() if i.type == "sponge")
                commands += self._pick(sponge) if held is not sponge else []
                commands += self._wipe(self.scene.items[goal.subject])
                held = sponge
                continue
            if held is not None and held is not subject:
                commands.append(self._at(self.scene.panda.ee_pose()[0], self._hand_yaw(), GRIPPER_OPEN))
                held = None
            commands += self._pick(subject) if held is not subject else []
            commands += self._place(subject, goal)
            # Back straight up after letting go, or the open fingers would drag the object along to the
            # next keypoint; not needed after the last goal.
            x, y, _, roll, pitch, yaw, _ = commands[-1]
            commands.append((x, y, int(world_to_grid([0, 0, self.scene.cfg.table_top + self.cfg.carry_height])[2]),
                             roll, pitch, yaw, GRIPPER_OPEN))
            ends_with_retreat = True
            held = None
        return commands[:-1] if ends_with_retreat else commands

    # ------------------------------------------------------------------ keypoints
    def _at(self, position, yaw_deg: float, gripper: int) -> Command:
        x, y, z = (int(v) for v in world_to_grid(position))
        return (x, y, z, DOWN_ROLL, DOWN_PITCH, int(deg_to_angle(yaw_deg)), gripper)

    def _grasp_yaw(self, item: Item) -> float:
        return grasp_yaw_deg(SHAPES[item.type], self.scene.yaw_deg(item))

    def _hand_yaw(self) -> float:
        return float(np.degrees(self.scene.p.getEulerFromQuaternion(self.scene.panda.ee_pose()[1])[2]) + 180.0) \
            % 360.0 - 180.0

    def _pick(self, item: Item) -> list[Command]:
        pos = self._position(item)
        yaw = self._grasp_yaw(item)
        top = self.scene.cfg.table_top
        return [self._at(pos + [0, 0, self.cfg.approach], yaw, GRIPPER_OPEN),
                self._at(pos, yaw, GRIPPER_CLOSED),
                self._at([pos[0], pos[1], top + self.cfg.carry_height], yaw, GRIPPER_CLOSED)]

    def _place(self, item: Item, goal: Goal) -> list[Command]:
        target = self.scene.items[goal.target]
        top, half = self.scene.cfg.table_top, item.height / 2
        yaw = self._grasp_yaw(item)
        if goal.kind == "inContainer":
            xy = self._container_spot(item, target)
            z = top + 0.008 + self.cfg.release_gap + half
        elif goal.kind == "stacked":
            base = self._position(target)
            xy, z = base[:2], base[2] + target.height / 2 + self.cfg.release_gap + half
        else:   # inSorterSlot: turn square footprints square to the opening
            opening = self.scene.slot_centre(target, item.type)
            xy, z = opening[:2], opening[2] + self.cfg.sorter_gap + half
            spec = SHAPES[item.type]
            if spec.symmetry_deg <= 90:
                period = spec.symmetry_deg
                yaw -= (self.scene.yaw_deg(item) + period / 2) % period - period / 2
        carry = top + self.cfg.carry_height
        self._placed[item.name] = np.array([xy[0], xy[1], z - self.cfg.release_gap])
        return [self._at([xy[0], xy[1], carry], yaw, GRIPPER_CLOSED),
                self._at([xy[0], xy[1], z], yaw, GRIPPER_OPEN)]

    def _container_spot(self, item: Item, container: Item) -> np.ndarray:
        """Where in the container to let go: its centre when it receives one object, otherwise one of
        two spots side by side, the one farthest from what is (or will be) in it already."""
        centre = self._position(container)[:2]
        count = sum(g.kind == "inContainer" and g.target == container.name for g in self.goals)
        if count < 2:
            return centre
        half = self.scene.cfg.container_inner / 2
        spots = [centre + [0.0, -half / 2], centre + [0.0, half / 2]]
        occupants = [self._position(o)[:2] for o in self.scene.items.values()
                     if o is not item and o is not container and o.coverage is None
                     and np.all(np.abs(self._position(o)[:2] - centre) < half)]
        return max(spots, key=lambda xy: min((float(np.linalg.norm(xy - q)) for q in occupants), default=1.0))

    def _wipe(self, area: Item) -> list[Command]:
        """Strokes along y with the sponge's long side across them (wrist yaw 0), pressed on the table."""
        centre = self.scene.pose(area)[0]
        top = self.scene.cfg.table_top
        press = top + SHAPES["sponge"].size[2] / 2
        (r0, r1), reach = self.cfg.wipe_rows, self.cfg.wipe_reach
        points = [(r0, -reach), (r0, reach), (r1, reach), (r1, -reach)]
        commands = [self._at([centre[0] + r0, centre[1] - reach, top + self.cfg.carry_height], 0.0, GRIPPER_CLOSED)]
        commands += [self._at([centre[0] + dx, centre[1] + dy, press], 0.0, GRIPPER_CLOSED) for dx, dy in points]
        commands.append(self._at([centre[0] + r1, centre[1] - reach, top + self.cfg.carry_height], 0.0,
                                 GRIPPER_CLOSED))
        return commands
