"""One deterministic, fully populated instance of every contract dataclass, built the same way in any
process, so tests can compare what crossed a process boundary or a bag with what was sent."""
import numpy as np

from era_ros.contract.action_space import Skill
from era_ros.contract.messages import (KIND_SKILL, KIND_VECTOR, AgentAction, ObjectState, Observation, Reward,
                                SimState, TaskInfo)


def image(size: int = 224) -> np.ndarray:
    rng = np.random.default_rng(size)
    return rng.integers(0, 256, (size, size, 3), dtype=np.uint8)


def objects() -> list[ObjectState]:
    return [ObjectState("red_star_1", "star", "red", (0.05, -0.35, 0.77), (0.0, 0.0, 0.3826834, 0.9238795), (35, 15, 17)),
            ObjectState("Cabinet_2", "Cabinet", "", (1.25, 2.5, 0.0), (0.0, 0.0, 0.0, 1.0), (-1, -1, -1))]


def observation(size: int = 224) -> Observation:
    return Observation("low-base-3-7f", 4, "low", "Pick up the star and place it into the silver container.",
                       image(size), objects(), "Last action is invalid. Ünïcode feedback ✓", False, True, True)


def task_info() -> TaskInfo:
    return TaskInfo("high-base-1-aa", "high", "eb_alfred_pybullet", "base", "seen", 1, 12345, "heat_and_place",
                    "Put a warm apple on the table.", 30,
                    [Skill(0, "find a Apple"), Skill(1, "pick up the Apple"), Skill(2, "put down the object in hand")])


def skill_action() -> AgentAction:
    return AgentAction("high-base-1-aa", 2, "<|think_start|>x<|think_end|><|action_start|>[1, 'pick up the Apple']<|action_end|>",
                       KIND_SKILL, 1, "pick up the Apple", (0.0,) * 7, True, "", "I see an apple.", "I found it.", "1. pick up")


def vector_action() -> AgentAction:
    return AgentAction("low-base-3-7f", 3, "raw", KIND_VECTOR, -1, "", (44.0, 23.0, 17.0, 0.0, 60.0, 90.0, 1.0),
                       False, "Y=130 is out of range [0, 100]")


def sim_state() -> SimState:
    return SimState("low-base-3-7f", 4, "low", ["near(red_star_1)", "inContainer(red_star_1,silver_container_1)"],
                    [True, False], False, False, True, "red_star_1", (0.1, -0.2, 0.9), (1.0, 0.0, 0.0, 0.0),
                    ["red_star_1"], objects(), "From left to right, I can see a red star at [35, 15, 17].")


def reward() -> Reward:
    return Reward("low-base-3-7f", 4, 3.0, 1.0, -0.5, 3.5, True, "success; new subgoal near(red_star_1)")
