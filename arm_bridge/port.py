"""The robot's standard ROS interfaces as a RobotPort: camera and object poses in, end-effector goals,
gripper commands and skills out, the arm's (or skill server's) verdict in.

The port runs its own node on its own executor thread: a step waits for the arm's status from inside the
driver node's action callback, and that status must still be delivered meanwhile. A status (or result)
counts for the goal sent last: the port clears it before it sends, so an earlier verdict cannot answer a
later goal.
"""
from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field, replace

from era_msgs.msg import ObjectArray
from geometry_msgs.msg import PoseArray, PoseStamped
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Image
from std_msgs.msg import Bool, Float64, String

from arm_bridge.camera import ImageError, to_rgb8
from arm_bridge.driver import Sensors
from arm_bridge.workspace import Goal
from era_ros.contract.action_space import Skill
from era_ros.contract.messages import ObjectState
from era_ros.graph.spin_thread import SpinThread

REACHED, DONE, FAILED = "reached", "done", "failed"


@dataclass
class PortConfig:
    camera_topic: str = field(default="robot/camera/image_raw", metadata={"help": "sensor_msgs/Image in (any common encoding)"})
    objects_topic: str = field(default="robot/objects", metadata={
        "help": "object poses in: era_msgs/ObjectArray, or geometry_msgs/PoseArray with objects_type PoseArray"})
    objects_type: str = field(default="ObjectArray", metadata={"help": "ObjectArray or PoseArray"})
    pose_names: str = field(default="", metadata={"help": "PoseArray: the objects' names, ';'-separated, in the array's order"})
    goal_topic: str = field(default="robot/goal_pose", metadata={"help": "geometry_msgs/PoseStamped out: end-effector goals"})
    goal_frame: str = field(default="world", metadata={"help": "frame_id of the goals (and of the object poses read)"})
    gripper_topic: str = field(default="robot/gripper", metadata={"help": "std_msgs/Float64 out: gripper opening in metres"})
    gripper_open_width: float = field(default=0.08, metadata={"help": "opening sent for Gripper = 1"})
    gripper_closed_width: float = field(default=0.0, metadata={"help": "opening sent for Gripper = 0"})
    status_topic: str = field(default="robot/goal_status", metadata={
        "help": "std_msgs/String in: 'reached', or 'failed: <why>', for the goal sent last"})
    skill_topic: str = field(default="robot/skill", metadata={"help": "std_msgs/String out: {\"id\": ..., \"name\": ...} (high level)"})
    skill_result_topic: str = field(default="robot/skill_result", metadata={
        "help": "std_msgs/String in: 'done', or 'failed: <why>', for the skill sent last"})
    success_topic: str = field(default="robot/task_success", metadata={
        "help": "std_msgs/Bool in: true when the task is achieved (an operator's or a detector's verdict); "
                "the episode then ends in success at its next turn"})


class RosRobotPort:
    def __init__(self, node: Node, config: PortConfig):
        """`node` only lends its name and namespace: the port's own node spins on the port's thread."""
        self.config = config
        self.node = Node(f"{node.get_name()}_port", namespace=node.get_namespace(), context=node.context)
        self.log = self.node.get_logger()
        self.lock = threading.Lock()
        self.cond = threading.Condition(self.lock)
        self.latest = Sensors()
        self.verdict: str | None = None
        self.bad_encodings: set[str] = set()
        self.goal_pub = self.node.create_publisher(PoseStamped, config.goal_topic, 10)
        self.gripper_pub = self.node.create_publisher(Float64, config.gripper_topic, 10)
        self.skill_pub = self.node.create_publisher(String, config.skill_topic, 10)
        self.node.create_subscription(Image, config.camera_topic, self.on_image, qos_profile_sensor_data)
        if config.objects_type == "PoseArray":
            self.node.create_subscription(PoseArray, config.objects_topic, self.on_poses, qos_profile_sensor_data)
        elif config.objects_type == "ObjectArray":
            self.node.create_subscription(ObjectArray, config.objects_topic, self.on_objects, qos_profile_sensor_data)
        else:
            raise ValueError(f"objects_type must be ObjectArray or PoseArray, got '{config.objects_type}'")
        self.node.create_subscription(String, config.status_topic, self.on_verdict, 10)
        self.node.create_subscription(String, config.skill_result_topic, self.on_verdict, 10)
        self.node.create_subscription(Bool, config.success_topic, self.on_success, 10)
        self.spinner = SpinThread(self.node, name="robot_port")

    def close(self) -> None:
        self.spinner.close()

    # --- in ------------------------------------------------------------------------------------------
    def on_image(self, msg: Image) -> None:
        try:
            image = to_rgb8(msg.encoding, msg.height, msg.width, msg.step, msg.data, bool(msg.is_bigendian))
        except ImageError as exc:
            if msg.encoding not in self.bad_encodings:   # once per kind of bad frame, not at camera rate
                self.bad_encodings.add(msg.encoding)
                self.log.error(f"{self.config.camera_topic}: frame dropped: {exc}")
            return
        with self.cond:
            self.latest = replace(self.latest, image=image, frames=self.latest.frames + 1)
            self.cond.notify_all()

    def on_objects(self, msg: ObjectArray) -> None:
        objects = [ObjectState(o.name, o.type, o.color, (o.pose.position.x, o.pose.position.y, o.pose.position.z),
                               (o.pose.orientation.x, o.pose.orientation.y, o.pose.orientation.z,
                                o.pose.orientation.w)) for o in msg.objects]
        with self.cond:
            self.latest = replace(self.latest, objects=objects)

    def on_poses(self, msg: PoseArray) -> None:
        names = [n.strip() for n in self.config.pose_names.split(";") if n.strip()]
        objects = [ObjectState(names[i] if i < len(names) else f"object_{i + 1}", "object", "",
                               (p.position.x, p.position.y, p.position.z),
                               (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))
                   for i, p in enumerate(msg.poses)]
        with self.cond:
            self.latest = replace(self.latest, objects=objects)

    def on_verdict(self, msg: String) -> None:
        with self.cond:
            self.verdict = msg.data
            self.cond.notify_all()

    def on_success(self, msg: Bool) -> None:
        with self.lock:
            self.latest = replace(self.latest, success=bool(msg.data))

    # --- RobotPort -----------------------------------------------------------------------------------
    def clear_success(self) -> None:
        with self.lock:
            self.latest = replace(self.latest, success=False)

    def sensors(self) -> Sensors:
        with self.lock:
            return self.latest

    def wait_frame(self, after: int, timeout: float) -> bool:
        with self.cond:
            return self.cond.wait_for(lambda: self.latest.frames > after, timeout)

    def move(self, goal: Goal, timeout: float) -> str | None:
        msg = PoseStamped()
        msg.header.frame_id = self.config.goal_frame
        msg.header.stamp = self.node.get_clock().now().to_msg()
        p, q = msg.pose.position, msg.pose.orientation
        (p.x, p.y, p.z), (q.x, q.y, q.z, q.w) = goal.position, goal.orientation
        failed = self._send_and_wait(self.goal_pub, msg, REACHED, timeout, self.config.status_topic)
        if failed is None:
            with self.lock:
                self.latest = replace(self.latest, gripper=goal.position)
        return failed

    def grip(self, open_: bool) -> None:
        self.gripper_pub.publish(Float64(data=self.config.gripper_open_width if open_ else self.config.gripper_closed_width))

    def skill(self, skill: Skill, timeout: float) -> str | None:
        msg = String(data=json.dumps({"id": skill.id, "name": skill.name}))
        return self._send_and_wait(self.skill_pub, msg, DONE, timeout, self.config.skill_result_topic)

    def _send_and_wait(self, pub, msg, ok: str, timeout: float, topic: str) -> str | None:
        """None when the answer is `ok`; else why not. A goal sent before the robot's reader is matched
        would be lost (volatile), so it waits for one first."""
        deadline = time.monotonic() + timeout
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                return f"nothing subscribes to {pub.topic_name}"
            time.sleep(0.01)
        with self.cond:
            self.verdict = None
        pub.publish(msg)
        with self.cond:
            if not self.cond.wait_for(lambda: self.verdict is not None, max(0.0, deadline - time.monotonic())):
                return f"no answer on {topic} within {timeout:g} s"
            verdict = self.verdict.strip()
        if verdict == ok:
            return None
        if verdict.startswith(FAILED):
            return verdict.removeprefix(FAILED).lstrip(":").strip() or "no reason given"
        return f"unexpected answer '{verdict}' (expected '{ok}' or '{FAILED}: <why>')"
