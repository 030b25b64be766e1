"""`era replay --mode lockstep` against an answering node over DDS, on a bag whose task info was recorded
after the episode's first observations (what a recorder matched late to the latched topic writes)."""
from __future__ import annotations

import subprocess
import sys
import time

import rclpy
from era_msgs.msg import AgentAction, Observation, TaskInfo
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer

from era_ros.bags.typestore import typestore
from era_ros.contract import topics


def write_bag(path, order):
    """`order`: ("obs", step) / ("info",) items in the order the bag holds them, one episode "ep"."""
    store = typestore()
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    obs_conn = writer.add_connection(f"/rec/{topics.OBSERVATION}", "era_msgs/msg/Observation", typestore=store)
    info_conn = writer.add_connection(f"/rec/{topics.TASK_INFO}", "era_msgs/msg/TaskInfo", typestore=store)
    for stamp, item in enumerate(order, start=1):
        if item[0] == "obs":
            writer.write(obs_conn, stamp, serialize_message(Observation(episode_id="ep", step=item[1])))
        else:
            writer.write(info_conn, stamp, serialize_message(TaskInfo(episode_id="ep", instruction="stack")))
    writer.close()


def test_lockstep_sends_the_task_info_ahead_of_the_observations_it_follows_in_the_bag(tmp_path):
    write_bag(tmp_path / "bag", [("obs", 0), ("obs", 1), ("info",), ("obs", 2)])
    rclpy.init()
    node = rclpy.create_node("answerer", namespace="/rp")
    tasks, answered, order = set(), [], []
    pub = node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])

    def on_task(msg):
        order.append("info")
        tasks.add(msg.episode_id)

    def on_observation(msg):   # like the agent node: no answer without the episode's task
        order.append(("obs", msg.step))
        if msg.episode_id in tasks:
            pub.publish(AgentAction(episode_id=msg.episode_id, step=msg.step, kind="none"))
            answered.append(msg.step)

    node.create_subscription(TaskInfo, topics.TASK_INFO, on_task, topics.READER_QOS[topics.TASK_INFO])
    node.create_subscription(Observation, topics.OBSERVATION, on_observation, topics.READER_QOS[topics.OBSERVATION])
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    replay = subprocess.Popen([sys.executable, "-m", "era_ros.cli", "replay", str(tmp_path / "bag"), "--namespace", "/rp",
                               "--mode", "lockstep", "--ack-timeout", "20", "--wait", "30", "--linger", "0"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while replay.poll() is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    out, _ = replay.communicate(timeout=30)
    for _ in range(20):
        executor.spin_once(timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
    assert replay.returncode == 0, out
    assert order == ["info", ("obs", 0), ("obs", 1), ("obs", 2)] and answered == [0, 1, 2]
