"""What a driver is, free of ROS: the protocol a simulator or robot implements, and the check every
driver applies before it touches the world.

A driver resets a task, executes one agent action and reports what it sees: the pybullet simulator in
sim_node, or a real-robot driver. era_ros.graph.driver_node wraps any such driver in the ROS contract of
docs/interfaces.md, so a new driver implements only `EnvironmentDriver`.
"""
from __future__ import annotations

from typing import Protocol

from era_ros.contract.action_space import Skill, low_level_violation, skill_violation
from era_ros.contract.messages import (HIGH, KIND_SKILL, KIND_VECTOR, LOW, AgentAction, Observation, SimState,
                                       TaskInfo)

# The environment feedback wording of the benchmarks (the seed's trajectories): a model trained on one
# driver's feedback reads another's the same way.
INVALID_PREFIX = "Last action is invalid."
SUCCESS_FEEDBACK = {LOW: "Last action was successful.",      # EB-Manipulation
                    HIGH: "Last action executed successfully."}  # EB-ALFRED


class EnvironmentDriver(Protocol):
    """What a simulator or robot must provide; see sim_node for the pybullet implementation."""

    level: str
    suite: str

    def reset(self, subset: str, index: int, split: str = "eval", seed: int = 0,
              instruction: str = "") -> tuple[TaskInfo, Observation]:
        """Start episode `index` of `subset`, or, given `instruction` (a reset whose task_id is free text),
        that task; ValueError / KeyError / IndexError refuse the reset with the exception's message."""

    def step(self, action: AgentAction) -> Observation:
        """Execute a structurally valid action (already checked here); preconditions are the driver's."""

    def reject(self, reason: str) -> Observation:
        """Count a refused action as a step, change nothing, and say why in the feedback."""

    def sim_state(self) -> SimState:
        ...

    def skills(self) -> list[Skill]:
        ...


def action_violation(action: AgentAction, level: str, skills: list[Skill]) -> str | None:
    """Why the driver must refuse this action before touching the world, or None."""
    if not action.parse_ok:
        return f"The output could not be parsed: {action.parse_error or 'unknown reason'}"
    if level == LOW:
        if action.kind != KIND_VECTOR:
            return f"a low-level environment expects a 7-D vector action, got kind '{action.kind}'"
        return low_level_violation(action.vector)
    if level == HIGH:
        if action.kind != KIND_SKILL:
            return f"a high-level environment expects a [id, 'name'] skill action, got kind '{action.kind}'"
        return skill_violation(action.skill_id, action.skill_name, skills)
    return f"unknown task level '{level}'"
