"""Drivers that break the contract on purpose, each in its own process, for `era check-driver` to catch:

    python -m tests.integration.broken_driver FAULT --ros-args -r __ns:=/x

FAULT: none (a correct driver: the checker's baseline), step_skip (counts two steps per action),
volatile_task_info (task_info not latched), no_dedup (executes every action it hears, stale or repeated).
"""
from __future__ import annotations

import sys

import numpy as np
from era_msgs.msg import TaskInfo as TaskInfoMsg

from era_ros.contract import convert, topics
from era_ros.contract.driver import INVALID_PREFIX, SUCCESS_FEEDBACK
from era_ros.contract.messages import LOW, Observation, SimState, TaskInfo
from era_ros.graph.driver_node import DriverNode
from era_ros.graph.node_runtime import run_node


class TinyDriver:
    """Six steps of nothing: an episode the checker can drive to its limit in a second."""

    level, suite = LOW, "broken"

    def __init__(self, stride: int = 1):
        self.stride, self.info, self.step_count = stride, None, 0

    def reset(self, subset, index, split="eval", seed=0, instruction=""):
        self.info = TaskInfo(f"broken-{index}", LOW, self.suite, subset, "unseen", index, seed, "noop",
                             instruction or "do nothing", 6)
        self.step_count = 0
        return self.info, self.observation("", True)

    def step(self, action):
        return self.advance(SUCCESS_FEEDBACK[LOW], True)

    def reject(self, reason):
        return self.advance(f"{INVALID_PREFIX} {reason}", False)

    def advance(self, feedback, valid):
        self.step_count += self.stride
        return self.observation(feedback, valid)

    def observation(self, feedback, valid):
        return Observation(self.info.episode_id, self.step_count, LOW, self.info.instruction,
                           np.zeros((8, 8, 3), np.uint8), feedback=feedback, last_action_valid=valid,
                           done=self.step_count >= self.info.max_steps)

    def sim_state(self):
        return SimState(self.info.episode_id, self.step_count, LOW)

    def skills(self):
        return []


class BrokenDriverNode(DriverNode):
    def __init__(self, fault: str):
        self.fault = fault
        super().__init__("broken_driver", lambda node: TinyDriver(stride=2 if fault == "step_skip" else 1))
        if fault == "volatile_task_info":
            self.destroy_publisher(self.pubs[topics.TASK_INFO])
            self.pubs[topics.TASK_INFO] = self.create_publisher(TaskInfoMsg, topics.TASK_INFO, topics.TURN_QOS)

    def on_action(self, msg):
        if self.fault != "no_dedup":
            return super().on_action(msg)
        self.publish_turn(self.driver.reject("refused") if not msg.parse_ok else self.driver.step(convert.msg_to_action(msg)))


if __name__ == "__main__":
    fault = sys.argv.pop(1)
    sys.exit(run_node(lambda: BrokenDriverNode(fault), None, "broken_driver", __doc__))
