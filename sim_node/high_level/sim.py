"""HighLevelSim: the EB-ALFRED-like suite (numbered skills [id, 'name'], at most 30 per episode)."""
from __future__ import annotations

import numpy as np

from era_ros.contract.action_space import Skill, skill_violation
from era_ros.contract.messages import HIGH, KIND_SKILL, AgentAction, ObjectState, SimState
from sim_node.high_level import tasks
from sim_node.high_level.expert import Planner
from sim_node.high_level.scene import HouseConfig, HouseScene
from sim_node.high_level.skills import Command, SkillRunner, commands, skill_set, skill_text
from sim_node.simulator import Simulator, Task


class HighLevelSim(Simulator):
    level = HIGH
    suite = "eb_alfred_pybullet"
    max_steps = 30

    def __init__(self, image_size: int = 500, seed: int = 0, gui: bool = False,
                 house: HouseConfig = HouseConfig(), task_type: str | None = None):
        super().__init__(image_size, seed, gui)
        self.house = house
        self.task_type = task_type   # fix the task type (tests, per-type statistics); None: drawn per episode
        self.scene: HouseScene | None = None
        self._commands: list[Command] = []
        self._skills: list[Skill] = []
        self.runner: SkillRunner | None = None

    def _build(self, subset: str, rng: np.random.Generator) -> Task:
        def empty_scene() -> HouseScene:
            self._fresh_world()
            return HouseScene(self.p, self.house)

        self.scene, task = tasks.generate(empty_scene, subset, rng, task_type=self.task_type)
        self._commands = commands(self.scene)
        self._skills = skill_set(self._commands)
        self.runner = SkillRunner(self.scene, task.params["special"])
        return task

    def skills(self) -> list[Skill]:
        return list(self._skills)

    # ------------------------------------------------------------------ actions
    def _violation(self, action: AgentAction) -> str | None:
        if action.kind != KIND_SKILL:
            return "This task takes a skill [action_id, 'action_name'] from the skill set."
        return skill_violation(action.skill_id, action.skill_name, self._skills)

    def _execute(self, action: AgentAction) -> str | None:
        return self.runner.run(self._commands[action.skill_id])

    # ------------------------------------------------------------------ state
    def _subgoal_status(self) -> list[bool]:
        return [g.holds(self.scene) for g in self.task.params["goals"]]

    def _objects(self) -> list[ObjectState]:
        return []     # EB-ALFRED shows the agent only its camera image and the feedback text

    def ground_truth_objects(self) -> list[ObjectState]:
        s = self.scene
        out = []
        for t in s.things.values():
            pos, orn = s.p.getBasePositionAndOrientation(t.body)
            out.append(ObjectState(name=t.name, type=t.type, position=tuple(float(v) for v in pos),
                                   orientation=tuple(float(v) for v in orn)))
        return out

    def _fill_sim_state(self, state: SimState) -> None:
        s = self.scene
        state.held_object = s.held
        state.gripper_position = tuple(float(v) for v in s.hand_position())
        state.objects_left_to_right = self.ground_truth_objects()
        state.visual_description = self.describe()

    def describe(self) -> str:
        """A ground-truth sentence of what the robot's camera shows (the paper's ALFRED descriptions are free
        text): the place, whether it is open, the objects in view and the hand; what lies in a closed
        receptacle is out of sight and not named."""
        s = self.scene
        where = s.robot_place or "the middle of the room"
        closed = [f for f in s.things.values() if f.openable and not s.joint_is_open(f)]
        here = [t.name for t in s.things.values() if t.pickable and t.name != s.held and s.place_of(t) == s.robot_place
                and not any(s.inside(t, f) for f in closed)]
        parts = [f"The robot is at {where}."]
        if s.robot_place and s.things[s.robot_place].openable:
            parts.append(f"{where} is {'open' if s.joint_is_open(s.things[where]) else 'closed'}.")
        if here:
            parts.append("It can reach " + ", ".join(here) + ".")
        parts.append(f"It is holding {s.held}." if s.held else "Its hand is empty.")
        return " ".join(parts)

    def _camera(self):
        return self.scene.camera()

    # ------------------------------------------------------------------ expert
    def _expert_plan(self) -> list[int]:
        plan = Planner(self.scene, self.task.params["special"]).plan(self.task.params["goals"])
        return [self._commands.index(c) for c in plan]

    def _command_action(self, command: int) -> AgentAction:
        skill = self._skills[command]
        return AgentAction(episode_id=self.info.episode_id, step=self.step_count, raw_text=self._command_text(command),
                           kind=KIND_SKILL, skill_id=skill.id, skill_name=skill.name, parse_ok=True)

    def _command_text(self, command: int) -> str:
        return f"[{command}, '{skill_text(self._commands[command])}']"

    def _command_matches(self, command: int, action: AgentAction) -> bool:
        return action.kind == KIND_SKILL and action.skill_id == command
