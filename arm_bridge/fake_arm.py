"""`era-fake-arm`: a kinematic stand-in for a real arm and camera, on the standard topics the bridges use.

For tests and for users without hardware. It moves the end effector to each goal inside its reach (and
answers 'reached', else 'failed: <why>'), grasps the nearest object when the gripper closes near one,
carries it, and drops it where the gripper opens; a synthetic top-down camera (in a configurable
encoding, bgr8 by default, so the bridge's conversion runs) and the object poses are published at a fixed
rate. It also answers skills (`done` for any skill it is sent), so the skill bridge has a server too.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field

import numpy as np
from era_msgs.msg import ObjectArray, ObjectInfo
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image
from std_msgs.msg import Float64, String

from arm_bridge.port import DONE, FAILED, REACHED, PortConfig
from era_ros.graph.node_runtime import declare_config, run_node

COLOURS = {"red": (220, 40, 40), "green": (40, 180, 60), "blue": (40, 70, 220), "yellow": (230, 210, 40)}


@dataclass
class FakeArmConfig:
    robot: PortConfig = field(default_factory=PortConfig, metadata={"help": "topic names (the bridges' defaults)"})
    objects: str = field(default="red_cube:0.25,-0.15,0.62;blue_cube:0.35,0.05,0.62;green_cube:0.15,0.2,0.62",
                         metadata={"help": "the scene: name:x,y,z entries, ';'-separated (the colour is the name's first word)"})
    reach_min: tuple[float, float, float] = field(default=(-0.2, -0.45, 0.6), metadata={"help": "reachable box, lower corner (m)"})
    reach_max: tuple[float, float, float] = field(default=(0.65, 0.45, 1.2), metadata={"help": "reachable box, upper corner (m)"})
    start: tuple[float, float, float] = field(default=(0.2, 0.0, 0.9), metadata={"help": "end-effector start position (m)"})
    grasp_radius: float = field(default=0.05, metadata={"help": "a closing gripper grasps an object this near (m)"})
    image_width: int = field(default=320, metadata={"help": "camera width (px)"})
    image_height: int = field(default=240, metadata={"help": "camera height (px)"})
    encoding: str = field(default="bgr8", metadata={"help": "camera encoding: rgb8, bgr8 or mono8"})
    rate_hz: float = field(default=10.0, metadata={"help": "camera and object publishing rate"})


class FakeArmWorld:
    """The kinematics, free of ROS: where the gripper and the objects are, what it holds."""

    def __init__(self, cfg: FakeArmConfig):
        self.cfg = cfg
        self.gripper = np.array(cfg.start, dtype=float)
        self.objects = parse_objects(cfg.objects)
        self.held: str | None = None

    def move(self, position) -> str | None:
        p = np.asarray(position, dtype=float)
        if np.any(p < self.cfg.reach_min) or np.any(p > self.cfg.reach_max):
            return f"the goal {np.round(p, 3).tolist()} is out of reach"
        self.gripper = p
        if self.held:
            self.objects[self.held] = p.copy()
        return None

    def grip(self, width: float) -> None:
        if width > 0.01:
            self.held = None
            return
        if self.held is None and self.objects:
            name, pos = min(self.objects.items(), key=lambda kv: np.linalg.norm(kv[1] - self.gripper))
            if np.linalg.norm(pos - self.gripper) <= self.cfg.grasp_radius:
                self.held = name

    def render(self) -> np.ndarray:
        """Top-down view of the reachable box: objects as squares, the gripper as a cross."""
        h, w = self.cfg.image_height, self.cfg.image_width
        image = np.full((h, w, 3), 150, dtype=np.uint8)
        lo, hi = np.array(self.cfg.reach_min[:2]), np.array(self.cfg.reach_max[:2])

        def pixel(p):
            u = (p[1] - lo[1]) / (hi[1] - lo[1]) * (w - 1)
            v = (p[0] - lo[0]) / (hi[0] - lo[0]) * (h - 1)
            return int(np.clip(v, 0, h - 1)), int(np.clip(u, 0, w - 1))

        for name, pos in self.objects.items():
            r, c = pixel(pos)
            image[max(0, r - 8): r + 8, max(0, c - 8): c + 8] = COLOURS.get(name.split("_")[0], (250, 250, 250))
        r, c = pixel(self.gripper)
        image[max(0, r - 12): r + 12, c] = 0
        image[r, max(0, c - 12): c + 12] = 0
        return image


def parse_objects(text: str) -> dict[str, np.ndarray]:
    out = {}
    for entry in filter(None, (e.strip() for e in text.split(";"))):
        name, _, xyz = entry.partition(":")
        values = [float(v) for v in xyz.split(",")]
        if len(values) != 3:
            raise ValueError(f"objects: '{entry}' is not name:x,y,z")
        out[name.strip()] = np.array(values)
    return out


class FakeArmNode(Node):
    def __init__(self):
        super().__init__("fake_arm")
        self.cfg = declare_config(self, FakeArmConfig)
        if self.cfg.encoding not in ("rgb8", "bgr8", "mono8"):
            raise ValueError(f"encoding must be rgb8, bgr8 or mono8, got '{self.cfg.encoding}'")
        self.world = FakeArmWorld(self.cfg)
        t = self.cfg.robot
        self.camera = self.create_publisher(Image, t.camera_topic, qos_profile_sensor_data)
        self.poses = self.create_publisher(ObjectArray, t.objects_topic, qos_profile_sensor_data)
        self.status = self.create_publisher(String, t.status_topic, 10)
        self.skill_result = self.create_publisher(String, t.skill_result_topic, 10)
        self.create_subscription(PoseStamped, t.goal_topic, self.on_goal, 10)
        self.create_subscription(Float64, t.gripper_topic, lambda m: self.world.grip(m.data), 10)
        self.create_subscription(String, t.skill_topic, self.on_skill, 10)
        self.create_timer(1.0 / self.cfg.rate_hz, self.publish_sensors)

    def on_goal(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        failed = self.world.move((p.x, p.y, p.z))
        self.status.publish(String(data=REACHED if failed is None else f"{FAILED}: {failed}"))

    def on_skill(self, msg: String) -> None:
        try:
            name = json.loads(msg.data)["name"]
        except (ValueError, KeyError, TypeError):
            self.skill_result.publish(String(data=f"{FAILED}: cannot read the skill {msg.data!r}"))
            return
        self.get_logger().info(f"skill '{name}'")
        self.skill_result.publish(String(data=DONE))

    def publish_sensors(self) -> None:
        stamp = self.get_clock().now().to_msg()
        rgb = self.world.render()
        pixels = {"rgb8": rgb, "bgr8": rgb[..., ::-1], "mono8": rgb.mean(axis=2).astype(np.uint8)[..., None]}[self.cfg.encoding]
        image = Image(height=pixels.shape[0], width=pixels.shape[1], encoding=self.cfg.encoding,
                      step=pixels.shape[1] * pixels.shape[2], data=np.ascontiguousarray(pixels).tobytes())
        image.header.stamp, image.header.frame_id = stamp, "fake_camera"
        self.camera.publish(image)
        objects = ObjectArray(objects=[ObjectInfo(name=name, type="cube", color=name.split("_")[0])
                                       for name in self.world.objects])
        objects.header.stamp, objects.header.frame_id = stamp, self.cfg.robot.goal_frame
        for info, pos in zip(objects.objects, self.world.objects.values()):
            info.pose.position.x, info.pose.position.y, info.pose.position.z = (float(v) for v in pos)
            info.pose.orientation.w = 1.0
        self.poses.publish(objects)


def main(args=None):
    return run_node(FakeArmNode, args, "era-fake-arm", __doc__)


if __name__ == "__main__":
    sys.exit(main())
