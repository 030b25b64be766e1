"""`era-agent-node`: the agent node (agent_node.ros_node) as a `ros2 run`-style executable.

This module imports nothing heavy, so that a stop signal arriving while torch and transformers load (they
take seconds) ends the program quietly, as it would end the running node.
"""
from __future__ import annotations

import sys

from era_ros.graph.early_stop import stop_quietly_until_running
from era_ros.offline import stay_offline


def main(args=None):
    stop_quietly_until_running("era-agent-node")   # before the imports below
    stay_offline()
    from agent_node import ros_node
    from era_ros.graph.node_runtime import run_node

    return run_node(ros_node.AgentNode, args, "era-agent-node", ros_node.__doc__)


if __name__ == "__main__":
    sys.exit(main())
