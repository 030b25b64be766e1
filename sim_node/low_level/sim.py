"""LowLevelSim: the EB-Manipulation-like suite (7-D discrete end-effector actions, at most 15 per episode)."""
from __future__ import annotations

import numpy as np

from era_ros.contract.action_space import angle_to_deg, grid_to_world, low_level_violation
from era_ros.contract.messages import KIND_VECTOR, LOW, AgentAction, ObjectState, SimState
from era_ros.agent_framework.visual_description import describe, left_to_right
from sim_node.low_level import tasks
from sim_node.low_level.expert import Command, Expert
from sim_node.low_level.scene import Scene, SceneConfig, camera_matrices
from sim_node.simulator import Simulator, Task


class LowLevelSim(Simulator):
    level = LOW
    suite = "eb_manipulation_pybullet"
    max_steps = 15

    def __init__(self, image_size: int = 500, seed: int = 0, gui: bool = False,
                 scene: SceneConfig = SceneConfig(), family: str | None = None):
        super().__init__(image_size, seed, gui)
        self.scene_config = scene
        self.family = family       # fix the task family (tests, per-family statistics); None: drawn per episode
        self.scene: Scene | None = None

    def _build(self, subset: str, rng: np.random.Generator) -> Task:
        def empty_scene() -> Scene:
            self._fresh_world()
            return Scene(self.p, self.scene_config)

        self.scene, task = tasks.generate(empty_scene, subset, rng, family=self.family)
        self.scene.settle()
        return task

    # ------------------------------------------------------------------ actions
    def _violation(self, action: AgentAction) -> str | None:
        if action.kind != KIND_VECTOR:
            return "This task takes a 7-D action [X, Y, Z, Roll, Pitch, Yaw, Gripper]."
        return low_level_violation(action.vector)

    def _execute(self, action: AgentAction) -> str | None:
        v = [int(x) for x in action.vector]
        position = grid_to_world(v[:3])
        if position[2] < self.scene.cfg.table_top:
            return f"The gripper cannot move below the table surface (Z={v[2]})."
        orientation = self.p.getQuaternionFromEuler(np.radians(angle_to_deg(v[3:6])).tolist())
        _, error = self.scene.panda.solve(position, orientation)
        if error > self.scene.panda.cfg.reach_tolerance:
            return f"The pose {v[:6]} is out of the arm's reach."
        self.scene.panda.move_to(position, orientation, on_step=self.scene.sample_wiping)
        self.scene.panda.set_gripper(bool(v[6]), on_step=self.scene.sample_wiping)
        return None

    # ------------------------------------------------------------------ state
    def goal_met(self, goal: tasks.Goal) -> bool:
        s, items = self.scene, self.scene.items
        subject = items[goal.subject]
        if goal.kind == "inContainer":
            return s.in_container(subject, items[goal.target])
        if goal.kind == "stacked":
            return s.stacked(subject, items[goal.target])
        if goal.kind == "inSorterSlot":
            return s.in_sorter_slot(subject, items[goal.target])
        return s.wiped(subject)

    def _subgoal_status(self) -> list[bool]:
        return [self.goal_met(g) for g in self.task.params["goals"]]

    def _objects(self) -> list[ObjectState]:
        return self.scene.object_states()

    def _fill_sim_state(self, state: SimState) -> None:
        pos, orn = self.scene.panda.ee_pose()
        held = self.scene.held()
        state.held_object = held.name if held else ""
        state.gripper_position = tuple(float(v) for v in pos)
        state.gripper_orientation = tuple(float(v) for v in orn)
        state.target_objects = list(self.task.params["targets"])
        objects = left_to_right(self.scene.object_states())
        for o in objects:   # the description's colour is read from the rendered body (stage i)
            o.color = self.scene.rendered_color(self.scene.items[o.name])
        state.objects_left_to_right = objects
        state.visual_description = describe(objects)

    def _camera(self):
        return camera_matrices(self.scene_config)

    # ------------------------------------------------------------------ expert
    def _expert_plan(self) -> list[Command]:
        return Expert(self.scene, self.task.params["goals"], self.goal_met).plan()

    def _command_action(self, command: Command) -> AgentAction:
        return AgentAction(episode_id=self.info.episode_id, step=self.step_count, raw_text=self._command_text(command),
                           kind=KIND_VECTOR, vector=tuple(float(v) for v in command), parse_ok=True)

    def _command_text(self, command: Command) -> str:
        return "[" + ", ".join(str(int(v)) for v in command) + "]"

    def _command_matches(self, command: Command, action: AgentAction) -> bool:
        return action.kind == KIND_VECTOR and tuple(int(v) for v in action.vector) == tuple(command)
