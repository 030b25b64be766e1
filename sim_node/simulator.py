"""The simulator contract the ROS node wraps, and the episode bookkeeping both suites share.

Each suite (LowLevelSim, HighLevelSim) supplies only its scene, its action semantics and its expert; step
counting, termination, feedback wording, frame recording, the expert's plan cursor and the SimState
assembly live here once, so the two suites cannot disagree on them. Everything is ROS-free: the node
(and a future real-robot driver) converts these dataclasses to messages.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
from pybullet_utils.bullet_client import BulletClient

from era_ros.contract.action_space import Skill
from era_ros.contract.messages import AgentAction, ObjectState, Observation, SimState, TaskInfo
from era_ros.contract import subsets
from era_ros.contract.driver import INVALID_PREFIX, SUCCESS_FEEDBACK
from sim_node import frames



@dataclass
class Task:
    """What a suite's episode builder decided: the words shown to the agent and the goal behind them."""

    task_type: str
    instruction: str
    subgoals: list[str]                      # PDDL-like predicate strings, evaluated every step
    params: dict[str, Any] = field(default_factory=dict)   # ground truth the checkers and expert read


@dataclass(frozen=True)
class ExpertStep:
    """The scripted expert's next action, and the whole remaining plan (this action first), as text."""

    action: AgentAction
    plan: list[str]


@dataclass(frozen=True)
class PhysicsConfig:
    time_step: float = field(default=1 / 240, metadata={"help": "physics step (s); 240 Hz as pybullet's default"})
    solver_iterations: int = field(default=50, metadata={"help": "constraint solver iterations per step"})


class Simulator(ABC):
    """One suite of tasks in one pybullet world (a DIRECT connection per instance)."""

    level: str
    suite: str
    subsets: tuple[str, ...] = subsets.SUBSETS
    max_steps: int

    def __init__(self, image_size: int = 500, seed: int = 0, gui: bool = False,
                 physics: PhysicsConfig = PhysicsConfig()):
        self.image_size = int(image_size)
        self.seed = int(seed)      # mixed into training seeds, so parallel workers see different scenes
        self.physics = physics
        self.p = BulletClient(connection_mode=pb.GUI if gui else pb.DIRECT)
        self.task: Task | None = None
        self.info: TaskInfo | None = None
        self.frames: list[np.ndarray] = []
        self.step_count = 0
        self.done = False
        self.success = False
        self.last_action_valid = True
        self._plan: list[Any] | None = None
        self.resets = 0

    # ------------------------------------------------------------------ the contract
    def reset(self, subset: str, index: int, split: str = "eval", seed: int = 0,
              instruction: str = "") -> tuple[TaskInfo, Observation]:
        if instruction:
            raise ValueError("the simulator runs its own tasks: reset with task_id 'subset/index' "
                             "(free-form instructions are for robot drivers)")
        train_seed = self.seed * 1_000_003 + int(seed)
        episode_seed = subsets.episode_seed(self.suite, subset, index, split, train_seed)
        self._fresh_world()
        self.task = self._build(subset, np.random.default_rng(episode_seed))
        self.step_count, self.done, self.success, self.last_action_valid = 0, False, False, True
        self.frames = []
        self._plan = None
        self.resets += 1
        self.info = TaskInfo(
            # unique per reset (the contract's promise): replaying an episode must not look like a duplicate
            episode_id=f"{subsets.episode_id(self.level, subset, index, split, train_seed)}-r{self.resets}",
            level=self.level, suite=self.suite, subset=subset, split=subsets.split_label(subset, split),
            index=int(index), seed=episode_seed, task_type=self.task.task_type,
            instruction=self.task.instruction, max_steps=self.max_steps, skills=self.skills())
        self.success = all(self._subgoal_status())
        return self.info, self._observation("")

    def step(self, action: AgentAction) -> Observation:
        if self.done:
            self.last_action_valid = False
            return self._observation(f"{INVALID_PREFIX} The episode is already over.")
        reason = self._violation(action)
        if reason is None:
            reason = self._execute(action)
        if reason is None:
            self._advance_plan(action)
        return self._finish_step(reason)

    def reject(self, reason: str) -> Observation:
        if self.done:
            self.last_action_valid = False
            return self._observation(f"{INVALID_PREFIX} The episode is already over.")
        return self._finish_step(reason)

    def sim_state(self) -> SimState:
        assert self.info is not None, "reset() first"
        status = self._subgoal_status()
        state = SimState(episode_id=self.info.episode_id, step=self.step_count, level=self.level,
                         subgoals=list(self.task.subgoals), subgoals_satisfied=status,
                         success=self.success, done=self.done, last_action_valid=self.last_action_valid)
        self._fill_sim_state(state)
        return state

    def render(self) -> np.ndarray:
        view, proj = self._camera()
        _, _, rgba, _, _ = self.p.getCameraImage(self.image_size, self.image_size, view, proj,
                                                 renderer=pb.ER_TINY_RENDERER,
                                                 flags=pb.ER_NO_SEGMENTATION_MASK)
        return np.asarray(rgba, dtype=np.uint8).reshape(self.image_size, self.image_size, 4)[:, :, :3].copy()

    def skills(self) -> list[Skill]:
        return []

    def expert(self) -> ExpertStep:
        assert self.task is not None, "reset() first"
        if not self._plan:     # none yet, a deviation, or used up without reaching the goal: plan afresh
            self._plan = self._expert_plan()
        if not self._plan:
            raise RuntimeError("the expert has no action left (the episode is solved or cannot be solved)")
        return ExpertStep(action=self._command_action(self._plan[0]),
                          plan=[self._command_text(c) for c in self._plan])

    def export_episode(self, directory: str | Path) -> list[Path]:
        """The episode's observations so far (reset first), one PNG per step."""
        return frames.save_frames(directory, self.frames)

    def close(self) -> None:
        if self.p is not None:
            self.p.disconnect()
            self.p = None

    # ------------------------------------------------------------------ shared bookkeeping
    def _fresh_world(self) -> None:
        """An empty world with our physics settings (resetSimulation drops them)."""
        self.p.resetSimulation()
        self.p.setGravity(0, 0, -9.81)
        self.p.setTimeStep(self.physics.time_step)
        self.p.setPhysicsEngineParameter(numSolverIterations=self.physics.solver_iterations,
                                         deterministicOverlappingPairs=1)

    def _finish_step(self, reason: str | None) -> Observation:
        self.step_count += 1
        self.last_action_valid = reason is None
        self.success = all(self._subgoal_status())
        self.done = self.success or self.step_count >= self.max_steps
        feedback = SUCCESS_FEEDBACK[self.level] if reason is None else f"{INVALID_PREFIX} {reason}"
        return self._observation(feedback)

    def _observation(self, feedback: str) -> Observation:
        image = self.render()
        self.frames.append(image)
        return Observation(episode_id=self.info.episode_id, step=self.step_count, level=self.level,
                           instruction=self.task.instruction, image=image, objects=self._objects(),
                           feedback=feedback, last_action_valid=self.last_action_valid,
                           done=self.done, success=self.success)

    def _advance_plan(self, action: AgentAction) -> None:
        """Keep the expert's plan while the executed actions are the expert's; replan after a deviation."""
        if self._plan and self._command_matches(self._plan[0], action):
            self._plan.pop(0)
        else:
            self._plan = None

    # ------------------------------------------------------------------ what a suite supplies
    @abstractmethod
    def _build(self, subset: str, rng: np.random.Generator) -> Task:
        """Create the episode's bodies in the (just reset) world and return its task."""

    @abstractmethod
    def _violation(self, action: AgentAction) -> str | None:
        """A structural problem the ROS layer should have caught (checked again: step never crashes)."""

    @abstractmethod
    def _execute(self, action: AgentAction) -> str | None:
        """Carry out a structurally valid action; the reason it is semantically invalid, or None."""

    @abstractmethod
    def _subgoal_status(self) -> list[bool]:
        """Truth of each of task.subgoals in the current physics state."""

    @abstractmethod
    def _objects(self) -> list[ObjectState]:
        """Observation.objects: what the agent is told about the scene."""

    @abstractmethod
    def _fill_sim_state(self, state: SimState) -> None:
        """Suite-specific ground truth (gripper pose, held object, descriptions)."""

    @abstractmethod
    def _camera(self) -> tuple[list[float], list[float]]:
        """View and projection matrices of the observation camera."""

    @abstractmethod
    def _expert_plan(self) -> list[Any]:
        """The expert's commands from the current ground-truth state to the goal."""

    @abstractmethod
    def _command_action(self, command: Any) -> AgentAction:
        ...

    @abstractmethod
    def _command_text(self, command: Any) -> str:
        ...

    @abstractmethod
    def _command_matches(self, command: Any, action: AgentAction) -> bool:
        ...
