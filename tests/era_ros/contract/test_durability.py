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
                                        topics.READER_QOS[topics.ACTION])
        executor = SingleThreadedExecutor()
        executor.add_node(reader_node)
        deadline = time.monotonic() + 20
        while len(got) < LONGEST_EPISODE and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert got == list(range(LONGEST_EPISODE))
        executor.shutdown()
    finally:
        rclpy.shutdown()


def test_a_burst_from_one_writer_does_not_push_another_writers_message_out_of_a_reader():
    """The reader does not spin while 1,000 stale actions arrive after the one real answer (a busy
    executor in the fault suite's storm). With a keep-last reader of the writers' depth the answer is
    evicted and never sent again; the readers' keep-all profile holds it until it is taken."""
    rclpy.init()
    try:
        node = rclpy.create_node("burst")
        got: list[str] = []
        node.create_subscription(AgentAction, topics.ACTION, lambda m: got.append(m.episode_id),
                                 topics.READER_QOS[topics.ACTION])
        agent = node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        storm = node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        deadline = time.monotonic() + 20
        while min(agent.get_subscription_count(), storm.get_subscription_count()) < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        agent.publish(AgentAction(episode_id="real", step=0, kind="none"))
        for step in range(1000):
            storm.publish(AgentAction(episode_id="stale", step=step % 15, kind="none"))
        time.sleep(1.0)   # every sample has reached the reader's queue before anything is taken
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + 20
        while "real" not in got and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert "real" in got, f"the real answer was lost; the reader took {len(got)} stale actions"
        executor.shutdown()
    finally:
        rclpy.shutdown()
