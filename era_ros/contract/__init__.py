"""The contract between a driver (simulator or robot) and the agent: message twins, topics and QoS,
conversions, action space and units, subsets, and the ROS-free driver protocol."""
