"""An actor repeats its answer until the next observation of the episode shows the driver took it."""
import time

import rclpy
from era_msgs.msg import AgentAction
from rclpy.executors import SingleThreadedExecutor

from era_ros.contract import topics
from era_ros.graph.action_resend import ActionResender


def spin_for(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


def test_the_action_is_repeated_until_a_later_turn_is_observed():
    rclpy.init()
    try:
        node = rclpy.create_node("resend_test")
        got: list[tuple[str, int]] = []
        node.create_subscription(AgentAction, topics.ACTION, lambda m: got.append((m.episode_id, m.step)),
                                 topics.READER_QOS[topics.ACTION])
        resender = ActionResender(node, node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION]),
                                  period_s=0.2)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        resender.publish(AgentAction(episode_id="ep", step=3, kind="none"))
        spin_for(executor, 1.0)
        assert resender.resent >= 3 and len(got) >= resender.resent and set(got) == {("ep", 3)}  # last in flight
        resender.observed("ep", 3)          # the same turn again (a re-published observation): keep repeating
        spin_for(executor, 0.5)
        assert resender.resent >= 5
        resender.observed("ep", 4)          # the driver stepped: no more repeats
        spin_for(executor, 0.3)
        repeats = resender.resent
        spin_for(executor, 0.6)
        assert resender.resent == repeats
        resender.publish(AgentAction(episode_id="ep", step=4, kind="none"))
        resender.observed("ep-next", 0)     # another episode started: the old answer is moot
        spin_for(executor, 0.6)
        assert resender.resent == repeats
        executor.shutdown()
    finally:
        rclpy.shutdown()
