"""`era-arm-bridge` and `era-skill-bridge`: the agent's contract on a real robot, through the interfaces the
robot already has (docs/driver.md). The contract side is era_ros.graph.driver_node.DriverNode, as for
the simulator; the episode logic is arm_bridge.driver, the robot's topics arm_bridge.port.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field

from arm_bridge.driver import ArmBridge, BridgeConfig, SkillBridge
from arm_bridge.port import PortConfig, RosRobotPort
from arm_bridge.workspace import Workspace
from era_ros.graph.driver_node import DriverNode
from era_ros.graph.node_runtime import declare_config, run_node


@dataclass
class ArmBridgeConfig:
    task: BridgeConfig = field(default_factory=BridgeConfig, metadata={"help": "tasks and episodes"})
    robot: PortConfig = field(default_factory=PortConfig, metadata={"help": "the robot's topics"})
    workspace: Workspace = field(default_factory=Workspace, metadata={"help": "grid -> goal frame, safety box"})


@dataclass
class SkillBridgeConfig:
    task: BridgeConfig = field(default_factory=BridgeConfig, metadata={"help": "tasks and episodes"})
    robot: PortConfig = field(default_factory=PortConfig, metadata={"help": "the robot's topics"})


class BridgeNode(DriverNode):
    def __init__(self, name: str, high_level: bool):
        self.high_level = high_level
        super().__init__(name, self._build)

    def _build(self, node):
        if self.high_level:
            cfg = declare_config(node, SkillBridgeConfig)
            self.port = RosRobotPort(node, cfg.robot)
            return SkillBridge(cfg.task, self.port)
        cfg = declare_config(node, ArmBridgeConfig)
        self.port = RosRobotPort(node, cfg.robot)
        return ArmBridge(cfg.task, self.port, cfg.workspace)

    def destroy_node(self):
        self.port.close()
        super().destroy_node()


def arm_main(args=None):
    return run_node(lambda: BridgeNode("arm_bridge", high_level=False), args, "era-arm-bridge", __doc__)


def skill_main(args=None):
    return run_node(lambda: BridgeNode("skill_bridge", high_level=True), args, "era-skill-bridge", __doc__)


if __name__ == "__main__":
    sys.exit(arm_main())
