"""The robot side of the contract, free of ROS: a low-level driver that moves a real arm to the pose a 7-D
action names, and a high-level driver that hands `[id, 'name']` to a skill server.

Both talk to the robot through a port (arm_bridge.port implements it over standard ROS topics), so the
episode logic — tasks, step counting, feedback, what is refused before the robot moves — does not depend
on ROS. What a robot cannot know stays empty: subgoals, and success unless an operator or a detector says
so on the success topic; the reward node then skips the terms it cannot compute (docs/interfaces.md).
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
import yaml

from arm_bridge.camera import square
from arm_bridge.workspace import Goal, Workspace
from era_ros.contract.action_space import Skill
from era_ros.contract.driver import INVALID_PREFIX, SUCCESS_FEEDBACK
from era_ros.contract.messages import HIGH, LOW, AgentAction, ObjectState, Observation, SimState, TaskInfo


@dataclass
class Sensors:
    """The robot's latest readings; `frames` counts camera frames, so a caller can wait for a newer one."""

    frames: int = 0
    image: np.ndarray | None = None              # rgb8, as the camera sends it (any size)
    objects: list[ObjectState] = field(default_factory=list)   # positions in the goal frame
    gripper: tuple[float, float, float] | None = None           # last reached goal, goal frame
    success: bool = False                        # the task is achieved, as someone who can tell says


class RobotPort(Protocol):
    def sensors(self) -> Sensors:
        ...

    def wait_frame(self, after: int, timeout: float) -> bool:
        """Until a camera frame newer than `after` arrived; False on timeout."""

    def move(self, goal: Goal, timeout: float) -> str | None:
        """Send the end-effector goal and wait for the arm's verdict: None reached, else why not."""

    def grip(self, open_: bool) -> None:
        ...

    def clear_success(self) -> None:
        """A new episode: an earlier task's success does not count for it."""

    def skill(self, skill: Skill, timeout: float) -> str | None:
        """Hand a skill to the skill server and wait for its result: None done, else why not."""


@dataclass(frozen=True)
class RobotTask:
    instruction: str
    task_type: str = "free_form"
    subset: str = "robot"
    max_steps: int = 0           # 0: the level's default
    skills: tuple[str, ...] = ()  # high level: the skill names, numbered in this order


def load_tasks(path: str) -> list[RobotTask]:
    """A YAML list of tasks (instruction, and optionally task_type, subset, max_steps, skills): what a reset
    by index runs. Unknown keys are refused, so a typo does not pass silently."""
    if not path:
        return []
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read tasks file {path}: {exc}") from exc
    if not isinstance(doc, list):
        raise ValueError(f"{path}: expected a YAML list of tasks")
    tasks = []
    for i, entry in enumerate(doc):
        if not isinstance(entry, dict) or "instruction" not in entry:
            raise ValueError(f"{path}: task {i} needs an `instruction`")
        try:
            tasks.append(RobotTask(**{**entry, "skills": tuple(entry.get("skills", ()))}))
        except TypeError as exc:
            raise ValueError(f"{path}: task {i}: {exc}") from exc
    return tasks


@dataclass
class BridgeConfig:
    tasks_file: str = field(default="", metadata={
        "help": "YAML list of tasks (instruction, task_type, subset, max_steps, skills) a reset by index runs; "
                "a reset whose task_id is free text runs that text instead"})
    image_size: int = field(default=500, metadata={"help": "side of the square observation image (the sim's camera)"})
    max_steps: int = field(default=0, metadata={"help": "step limit of an episode (0: 15 low level, 30 high level)"})
    skills: str = field(default="", metadata={
        "help": "high level: the skill set of a free-form task, ';'-separated, numbered in this order"})
    sensor_timeout_s: float = field(default=10.0, metadata={
        "help": "longest a reset waits for the first camera frame, and a step for a frame after the motion"})
    goal_timeout_s: float = field(default=30.0, metadata={"help": "longest a step waits for the arm's (or skill server's) result"})


MAX_STEPS = {LOW: 15, HIGH: 30}


class RobotDriver:
    """What both levels share: tasks, episodes, steps, the observation; subclasses execute an action."""

    level = LOW
    suite = "robot"

    def __init__(self, config: BridgeConfig, port: RobotPort):
        self.config, self.port = config, port
        self.tasks = load_tasks(config.tasks_file)
        self.info: TaskInfo | None = None
        self.step_count, self.done, self.last_valid, self.success = 0, False, True, False
        self.resets = itertools.count(1)

    def reset(self, subset: str, index: int, split: str = "eval", seed: int = 0,
              instruction: str = "") -> tuple[TaskInfo, Observation]:
        if instruction:
            task = RobotTask(instruction, subset=subset or "robot",
                             skills=tuple(s.strip() for s in self.config.skills.split(";") if s.strip()))
        elif not self.tasks:
            raise ValueError("no tasks_file is set: reset with the task's instruction as task_id")
        elif not 0 <= index < len(self.tasks):
            raise IndexError(f"task {index} is not in {self.config.tasks_file} (0..{len(self.tasks) - 1})")
        else:
            task = self.tasks[index]
        sensors = self.port.sensors()
        if sensors.image is None and not self.port.wait_frame(0, self.config.sensor_timeout_s):
            raise ValueError(f"no camera frame within {self.config.sensor_timeout_s:g} s")
        max_steps = task.max_steps or self.config.max_steps or MAX_STEPS[self.level]
        label = "task" if instruction else str(index)
        index = -1 if instruction else index   # the contract's index of a free-form task
        self.info = TaskInfo(episode_id=f"{self.suite}-{task.subset}-{label}-{int(time.time())}-r{next(self.resets)}",
                             level=self.level, suite=self.suite, subset=task.subset,
                             split="train" if split == "train" else "unseen", index=index,
                             seed=seed, task_type=task.task_type, instruction=task.instruction, max_steps=max_steps,
                             skills=[Skill(i, name) for i, name in enumerate(task.skills)])
        self.step_count, self.done, self.last_valid, self.success = 0, False, True, False
        self.port.clear_success()
        return self.info, self.observation("")

    def step(self, action: AgentAction) -> Observation:
        frames = self.port.sensors().frames
        reason = self.execute(action)
        if reason is None and not self.port.wait_frame(frames, self.config.sensor_timeout_s):
            reason = f"no camera frame after the action within {self.config.sensor_timeout_s:g} s"
        return self.finish(SUCCESS_FEEDBACK[self.level] if reason is None else f"{INVALID_PREFIX} {reason}",
                           valid=reason is None)

    def reject(self, reason: str) -> Observation:
        return self.finish(f"{INVALID_PREFIX} {reason}", valid=False)

    def finish(self, feedback: str, valid: bool) -> Observation:
        """The driver node passes no action after done, so every call counts a step."""
        self.step_count += 1
        self.last_valid = valid
        self.success = self.port.sensors().success
        self.done = self.success or self.step_count >= self.info.max_steps
        return self.observation(feedback)

    def observation(self, feedback: str) -> Observation:
        sensors = self.port.sensors()
        image = square(sensors.image, self.config.image_size)
        return Observation(episode_id=self.info.episode_id, step=self.step_count, level=self.level,
                           instruction=self.info.instruction, image=image, objects=self.objects(sensors),
                           feedback=feedback, last_action_valid=self.last_valid, done=self.done, success=self.success)

    def objects(self, sensors: Sensors) -> list[ObjectState]:
        return []

    def sim_state(self) -> SimState:
        """Only what the robot knows: no subgoals; success only if someone said so."""
        return SimState(episode_id=self.info.episode_id, step=self.step_count, level=self.level, done=self.done,
                        success=self.success, last_action_valid=self.last_valid)

    def skills(self) -> list[Skill]:
        return list(self.info.skills) if self.info else []

    def execute(self, action: AgentAction) -> str | None:
        raise NotImplementedError


class ArmBridge(RobotDriver):
    """Low level: a 7-D action is a pose goal in the robot's frame, then a gripper command."""

    level = LOW
    suite = "arm_bridge"

    def __init__(self, config: BridgeConfig, port: RobotPort, workspace: Workspace):
        super().__init__(config, port)
        self.workspace = workspace

    def execute(self, action: AgentAction) -> str | None:
        goal = self.workspace.goal(action.vector)
        refused = self.workspace.violation(goal)
        if refused:
            return refused
        failed = self.port.move(goal, self.config.goal_timeout_s)
        if failed:
            return f"the arm did not reach the goal: {failed}"
        self.port.grip(goal.gripper_open)
        return None

    def objects(self, sensors: Sensors) -> list[ObjectState]:
        """In the contract's frame with grid units, ordered by Y as the paper's additional_info is."""
        out = [ObjectState(o.name, o.type, o.color, self.workspace.to_contract(o.position), o.orientation,
                           self.workspace.grid(o.position)) for o in sensors.objects]
        return sorted(out, key=lambda o: o.position[1])

    def sim_state(self) -> SimState:
        state = super().sim_state()
        gripper = self.port.sensors().gripper
        state.gripper_position = self.workspace.to_contract(gripper) if gripper else None
        return state


class SkillBridge(RobotDriver):
    """High level: `[id, 'name']` (checked against the skill set by the contract) goes to a skill server."""

    level = HIGH
    suite = "skill_bridge"

    def execute(self, action: AgentAction) -> str | None:
        failed = self.port.skill(self.info.skills[action.skill_id], self.config.goal_timeout_s)
        return f"the skill failed: {failed}" if failed else None
