"""The pybullet simulator as a ROS 2 environment driver (`era-sim-node`), and the expert beside it.

The ROS side is era_ros.graph.driver_node.DriverNode (shared with real-robot drivers); this module only picks the
suite and builds the simulator. `era-expert-node` runs the same driver with the scripted expert composed
into the same process: the expert plans from the simulator's ground truth, which exists only there, but
it still answers over the real `observation`/`action` topics, so demonstrations are recorded exactly as
an agent's turns would be.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field

from era_ros.graph.driver_node import DriverNode
from era_ros.contract.messages import LOW
from era_ros.graph.node_runtime import declare_config, run_node
from sim_node.suites import make_simulator


@dataclass
class SimNodeConfig:
    suite: str = field(default=LOW, metadata={"help": "task level: low (EB-Manipulation-like) or high (EB-ALFRED-like)"})
    image_size: int = field(default=500, metadata={"help": "camera image side in pixels (the paper uses 500)"})
    seed: int = field(default=0, metadata={"help": "mixed into training-episode seeds (parallel workers differ)"})
    export_dir: str = field(default="", metadata={"help": "write each finished episode's frames as PNGs here"})


class SimNode(DriverNode):
    def __init__(self, name: str = "sim_node"):
        super().__init__(name, self._build)

    def _build(self, node):
        self.sim_config = declare_config(node, SimNodeConfig)
        return make_simulator(self.sim_config.suite, self.sim_config.image_size, self.sim_config.seed)

    def publish_turn(self, obs):
        msg = super().publish_turn(obs)
        if obs.done and self.sim_config.export_dir:
            paths = self.driver.export_episode(f"{self.sim_config.export_dir}/{obs.episode_id}")
            self.get_logger().info(f"episode {obs.episode_id}: {len(paths)} frames written")
        return msg


def main(args=None):
    return run_node(SimNode, args, "era-sim-node", __doc__)


if __name__ == "__main__":
    sys.exit(main())
