"""The background spin thread delivers callbacks while it runs and is gone once closed."""
from __future__ import annotations

import time

import pytest
import rclpy
from rclpy._rclpy_pybind11 import InvalidHandle
from std_msgs.msg import String

from era_ros.graph.spin_thread import SpinThread


def test_callbacks_arrive_while_spinning_and_the_thread_is_joined_by_close():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("spin_thread_test", context=context)
        got: list[str] = []
        node.create_subscription(String, "/spin_thread_test", lambda m: got.append(m.data), 10)
        publisher = node.create_publisher(String, "/spin_thread_test", 10)
        spinner = SpinThread(node)
        deadline = time.monotonic() + 10
        while not got and time.monotonic() < deadline:
            publisher.publish(String(data="hello"))
            time.sleep(0.05)
        assert got and got[0] == "hello"
        spinner.close()
        assert not spinner.thread.is_alive()
        with pytest.raises(InvalidHandle):    # the node is destroyed too
            node.get_node_names()
    finally:
        rclpy.try_shutdown(context=context)
