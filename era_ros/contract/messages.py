"""Plain-Python twins of the era_msgs messages.

The ROS-free cores (simulator, policy, reward, datasets) speak these dataclasses; only the thin node
shells convert them to and from messages (era_ros.contract.convert). That keeps every core importable and testable
without rclpy, and lets a real-robot driver reuse the same contract. Field meanings are documented once,
in msgs/msg/*.msg and docs/interfaces.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from era_ros.contract.action_space import Skill

HIGH, LOW = "high", "low"
KIND_SKILL, KIND_VECTOR, KIND_NONE = "skill", "vector", "none"


@dataclass
class ObjectState:
    name: str
    type: str
    color: str = ""
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)      # metres, world frame
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)  # quaternion x, y, z, w
    grid: tuple[int, int, int] = (-1, -1, -1)


@dataclass
class Observation:
    episode_id: str
    step: int
    level: str
    instruction: str
    image: np.ndarray                     # H x W x 3 uint8, rgb
    objects: list[ObjectState] = field(default_factory=list)
    feedback: str = ""
    last_action_valid: bool = True
    done: bool = False
    success: bool = False


@dataclass
class TaskInfo:
    episode_id: str
    level: str
    suite: str
    subset: str
    split: str
    index: int
    seed: int
    task_type: str
    instruction: str
    max_steps: int
    skills: list[Skill] = field(default_factory=list)


@dataclass
class AgentAction:
    episode_id: str
    step: int
    raw_text: str
    kind: str = KIND_NONE
    skill_id: int = -1
    skill_name: str = ""
    vector: tuple[float, ...] = (0.0,) * 7
    parse_ok: bool = False
    parse_error: str = ""
    visual_description: str = ""
    reasoning_and_reflection: str = ""
    language_plan: str = ""


@dataclass
class SimState:
    episode_id: str
    step: int
    level: str
    subgoals: list[str] = field(default_factory=list)
    subgoals_satisfied: list[bool] = field(default_factory=list)
    success: bool = False
    done: bool = False
    last_action_valid: bool = True
    held_object: str = ""
    gripper_position: tuple[float, float, float] | None = None      # None: the driver cannot tell
    gripper_orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    target_objects: list[str] = field(default_factory=list)
    objects_left_to_right: list[ObjectState] = field(default_factory=list)
    visual_description: str = ""


@dataclass
class Reward:
    episode_id: str
    step: int
    success: float = 0.0
    subgoal: float = 0.0
    behavior: float = 0.0
    total: float = 0.0
    done: bool = False
    detail: str = ""
