"""Small real rclpy nodes that the launcher and node-runtime tests start as child processes."""
import sys
import time
from dataclasses import dataclass, field

from rclpy.node import Node
from sensor_msgs.msg import Image

from era_ros.graph.node_runtime import declare_config, run_node


@dataclass
class InnerConfig:
    """A core's config nested in the node's: its fields become dotted parameters."""

    gain: float = field(default=0.5, metadata={"help": "a nested float"})
    limit: int | None = field(default=None, metadata={"help": "None unless set"})
    steps: int | None = field(default=1, metadata={"help": "'none' sets None"})


@dataclass
class FixtureConfig:
    label: str = field(default="none", metadata={"help": "a string parameter"})
    rate: float = field(default=1.0, metadata={"help": "a float parameter"})
    count: int = field(default=0, metadata={"help": "an int parameter"})
    fail_after: float = field(default=0.0, metadata={"help": "exit with code 3 after this many seconds (0: never)"})
    inner: InnerConfig = field(default_factory=InnerConfig, metadata={"help": "a nested config"})
    busy_finalizers: bool = field(default=False, metadata={
        "help": "spend most of the time in __del__ methods, where Python drops the exceptions they raise"})
    flood: bool = field(default=False, metadata={
        "help": "publish camera-sized images to its own topic every millisecond and take them"})


class SlowFinalizer:
    """A signal that lands in __del__ raises KeyboardInterrupt there, and Python only prints and drops it."""

    def __del__(self):
        end = time.perf_counter() + 0.008
        while time.perf_counter() < end:
            pass


class FixtureNode(Node):
    def __init__(self):
        super().__init__("fixture")
        self.config = declare_config(self, FixtureConfig)
        self.get_logger().info(f"namespace={self.get_namespace()} config={self.config!r}")
        if self.config.fail_after > 0:
            self.create_timer(self.config.fail_after, self.fail)
        if self.config.busy_finalizers:
            self.create_timer(0.01, lambda: SlowFinalizer())   # dropped at once: __del__ runs in the timer
            self.get_logger().info("finalizing")
        if self.config.flood:
            image = Image(height=112, width=112, encoding="rgb8", step=336, data=bytes(112 * 112 * 3))
            publisher = self.create_publisher(Image, "flood", 100)
            self.create_subscription(Image, "flood", lambda _msg: None, 100)
            self.create_timer(0.001, lambda: publisher.publish(image))
            self.get_logger().info("flooding")

    def fail(self):
        self.get_logger().error("failing on purpose")
        sys.exit(3)


def main(args=None):
    return run_node(FixtureNode, args, "fixture", "test fixture node")


if __name__ == "__main__":
    sys.exit(main())
