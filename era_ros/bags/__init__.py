"""rosbag2 bags on the rosbags library: the era_msgs typestore, reading episodes back, recording,
replay and `era bag info`."""
