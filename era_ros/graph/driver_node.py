"""The ROS node every driver runs in: the contract of docs/interfaces.md, written once.

All the ROS side lives here — the reset service, publishing the observation / camera / objects / task
info / sim state, matching each action to the episode and step it answers, refusing malformed or
out-of-range actions with feedback — so a new driver implements only
era_ros.contract.driver.EnvironmentDriver and inherits the exact contract.
"""
from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field

from era_msgs.msg import AgentAction as AgentActionMsg
from era_msgs.srv import Reset
from rclpy.node import Node
from sensor_msgs.msg import Image

from era_ros.contract import convert, topics
from era_ros.contract.driver import EnvironmentDriver, action_violation
from era_ros.contract.messages import Observation, TaskInfo
from era_ros.graph.node_runtime import declare_config


@dataclass
class DriverNodeConfig:
    publish_camera: bool = field(default=True, metadata={"help": "also publish camera/image_raw and objects"})
    frame_id: str = field(default="world", metadata={"help": "frame of object and gripper poses"})
    match_timeout_s: float = field(default=10.0, metadata={
        "help": "longest a reset waits for the readers its request names to be matched before it publishes "
                "the first observation anyway (with a warning)"})


class DriverNode(Node):
    """The ROS shell around an EnvironmentDriver; the driver never sees rclpy."""

    def __init__(self, name: str, make_driver: Callable[[Node], EnvironmentDriver]):
        """`make_driver(node)` may declare the driver's own parameters on the node before building it."""
        super().__init__(name)
        self.config = declare_config(self, DriverNodeConfig)
        self.driver = make_driver(self)
        self.task: TaskInfo | None = None
        self.current: Observation | None = None
        self.stale = 0   # stale actions in the current turn
        types = topics.message_types()
        self.pubs = {t: self.create_publisher(types[t], t, topics.QOS[t])
                     for t in (topics.OBSERVATION, topics.SIM_STATE, topics.TASK_INFO)}
        if self.config.publish_camera:
            self.pubs[topics.CAMERA] = self.create_publisher(Image, topics.CAMERA, topics.QOS[topics.CAMERA])
            self.pubs[topics.OBJECTS] = self.create_publisher(types[topics.OBJECTS], topics.OBJECTS,
                                                              topics.QOS[topics.OBJECTS])
        self.create_subscription(AgentActionMsg, topics.ACTION, self.on_action, topics.READER_QOS[topics.ACTION])
        self.create_service(Reset, topics.RESET, self.on_reset)
        self.get_logger().info(f"driver '{self.driver.suite}' ({self.driver.level} level) ready")

    # --- reset -------------------------------------------------------------------------------------
    def on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        subset, index, instruction = request.subset, request.index, ""
        if request.task_id:
            head, _, idx = request.task_id.partition("/")
            if idx.lstrip("-").isdigit():
                subset, index = head, int(idx)
            else:
                instruction = request.task_id   # free text: the task itself (robot drivers)
        try:
            self.task, obs = self.driver.reset(subset, index, request.split or "eval", request.seed,
                                               instruction=instruction)
        except (ValueError, KeyError, IndexError) as exc:
            response.ok, response.message = False, f"reset refused: {exc}"
            self.get_logger().error(response.message)
            return response
        stamp = self.get_clock().now().to_msg()
        self.pubs[topics.TASK_INFO].publish(convert.task_info_to_msg(self.task, stamp))
        self.wait_for_readers(request.observation_subscribers)
        msg = self.publish_turn(obs)
        response.ok, response.message, response.observation = True, f"episode {obs.episode_id}", msg
        self.get_logger().info(f"reset {subset}/{index} ({self.task.split}) -> episode {obs.episode_id}: "
                               f"{self.task.instruction}")
        return response

    def wait_for_readers(self, count: int) -> None:
        """Observations are volatile, so a reader that discovery has not matched yet would miss the first
        one and the episode would stall: the caller names how many readers it sees, and this waits until
        this driver's own publisher has matched them (DDS matches in its own threads)."""
        pub, deadline = self.pubs[topics.OBSERVATION], time.monotonic() + self.config.match_timeout_s
        while pub.get_subscription_count() < count:
            if time.monotonic() > deadline:
                self.get_logger().warn(f"observation: {pub.get_subscription_count()} of {count} readers matched "
                                       f"after {self.config.match_timeout_s:g} s; publishing anyway")
                return
            time.sleep(0.005)

    # --- actions -----------------------------------------------------------------------------------
    def on_action(self, msg: AgentActionMsg) -> None:
        cur = self.current
        if cur is None:
            self.get_logger().warn("action received before any reset; ignored")
            return
        if (msg.episode_id, msg.step) != (cur.episode_id, cur.step):
            self.stale += 1
            if self.stale == 1:   # one line per turn: a flood of them must not cost a log line each
                self.get_logger().warn(f"stale action for {msg.episode_id}/{msg.step} ignored "
                                       f"(current turn is {cur.episode_id}/{cur.step})")
            return
        if cur.done:
            self.get_logger().warn(f"action for finished episode {cur.episode_id} ignored; call reset")
            return
        action = convert.msg_to_action(msg)
        reason = action_violation(action, self.driver.level, self.task.skills if self.task else [])
        try:
            obs = self.driver.reject(reason) if reason else self.driver.step(action)
        except Exception as exc:  # a driver bug must not take the graph down mid-episode
            self.get_logger().error(f"driver failed on {action.kind} action: {exc}\n{traceback.format_exc()}")
            obs = self.driver.reject(f"the environment could not execute the action ({type(exc).__name__})")
        if reason:
            self.get_logger().info(f"step {cur.step}: rejected: {reason}")
        self.publish_turn(obs)

    def publish_turn(self, obs: Observation):
        """Sim state first, so the reward node has the ground truth when the agent sees the observation."""
        stamp = self.get_clock().now().to_msg()
        if self.stale > 1:
            self.get_logger().warn(f"{self.stale} stale actions ignored in turn {self.current.episode_id}/{self.current.step}")
        self.current, self.stale = obs, 0
        self.pubs[topics.SIM_STATE].publish(convert.sim_state_to_msg(self.driver.sim_state(), stamp))
        msg = convert.observation_to_msg(obs, stamp)
        if self.config.publish_camera:
            msg.image.header.frame_id = "camera"
            self.pubs[topics.CAMERA].publish(msg.image)
            self.pubs[topics.OBJECTS].publish(convert.objects_to_msg(obs.episode_id, obs.step, obs.objects, stamp))
        self.pubs[topics.OBSERVATION].publish(msg)
        return msg
