"""The running ROS graph: node runtime, the driver base node, the reward node, the episode client and
the launcher that starts a graph from YAML."""
