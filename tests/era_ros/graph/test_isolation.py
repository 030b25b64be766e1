"""Two graphs side by side on one machine, same namespace, different ROS_DOMAIN_ID: neither sees the
other's nodes or answers the other's reset (how the tests, and several experiments, share a machine)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from era_msgs.srv import Reset
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

BIN = Path(sys.executable).parent


def test_graphs_in_two_domains_do_not_see_each_other():
    base = int(os.environ["ROS_DOMAIN_ID"])            # the test run's own (tests/conftest.py)
    domains = {"low": 110 + (base - 109) % 121, "high": 110 + (base - 108) % 121}   # 110..230, not the run's
    sims = {suite: subprocess.Popen([str(BIN / "era-sim-node"), "--ros-args", "-r", "__ns:=/iso", "-r", f"__node:=sim_{suite}",
                                     "-p", f"suite:={suite}", "-p", "image_size:=32"],
                                    env={**os.environ, "ROS_DOMAIN_ID": str(domain)},
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            for suite, domain in domains.items()}
    try:
        for suite, domain in domains.items():
            context = Context()
            rclpy.init(context=context, domain_id=domain)
            node = rclpy.create_node("iso_probe", context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            client = node.create_client(Reset, "/iso/reset")
            assert client.wait_for_service(timeout_sec=60)
            future = client.call_async(Reset.Request(task_id="base/0"))
            end = time.monotonic() + 60
            while not future.done() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            end = time.monotonic() + 10
            while f"sim_{suite}" not in (names := {n for n, _ in node.get_node_names_and_namespaces()}) \
                    and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            executor.spin_once(timeout_sec=1.0)   # time for a node of the other domain to show up, if it could
            names = {n for n, _ in node.get_node_names_and_namespaces()}
            executor.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)
            other = next(s for s in domains if s != suite)
            assert future.result().observation.level == suite            # this domain's simulator answered
            assert f"sim_{suite}" in names and f"sim_{other}" not in names, names
    finally:
        for p in sims.values():
            p.send_signal(signal.SIGINT)
            p.communicate(timeout=30)
