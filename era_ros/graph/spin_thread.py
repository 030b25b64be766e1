"""A node spun in a background thread, for code whose own thread blocks on queues or services.

Shutting an executor down, or destroying its node, while another thread is inside `spin()` races with
that thread's wait set. A test whose probe node was closed that way hung for minutes once, with that
thread still spinning (docs/results.md, "The test suite"); the race is the likely cause. So the thread
here spins in short slices and is stopped and joined before anything it uses goes away.
"""
from __future__ import annotations

import threading

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

SLICE_S = 0.1   # how long close() waits at most for the slice in progress; short enough not to be noticed


class SpinThread:
    def __init__(self, node: Node, name: str = "spin"):
        self.node = node
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.closing = threading.Event()
        self.thread = threading.Thread(target=self._spin, name=name, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            while not self.closing.is_set() and self.node.context.ok():
                self.executor.spin_once(timeout_sec=SLICE_S)
        except ExternalShutdownException:
            pass
        except Exception:
            # A signal shuts the context down under a slice in progress, and what rclpy raises then
            # varies; only an error while the node is still meant to run is one to report.
            if self.node.context.ok() and not self.closing.is_set():
                raise

    def close(self) -> None:
        """Stop and join the thread, then shut the executor down and destroy the node."""
        self.closing.set()
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
