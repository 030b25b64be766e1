"""A reader that discovery matches late in an episode still gets every turn of it from the durable topics."""
import time

import rclpy
from era_msgs.msg import AgentAction
from rclpy.executors import SingleThreadedExecutor

from era_ros.contract import topics

LONGEST_EPISODE = 30   # the high level's step limit (sim_node/high_level/sim.py)


def test_a_reader_created_after_a_whole_episode_receives_all_its_actions():
    rclpy.init()
    try:
        writer_node = rclpy.create_node("durable_writer")
        reader_node = rclpy.create_node("late_reader")
        pub = writer_node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        for step in range(LONGEST_EPISODE):
            pub.publish(AgentAction(episode_id="late-join", step=step, kind="none"))
        got: list[int] = []
        reader_node.create_subscription(AgentAction, topics.ACTION, lambda m: got.append(m.step),
                                        topics.QOS[topics.ACTION])
        executor = SingleThreadedExecutor()
        executor.add_node(reader_node)
        deadline = time.monotonic() + 20
        while len(got) < LONGEST_EPISODE and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert got == list(range(LONGEST_EPISODE))
        executor.shutdown()
    finally:
        rclpy.shutdown()
