"""Conversions between the plain dataclasses of era_ros.contract.messages and era_msgs messages.

Images travel as raw bytes (`ndarray.tobytes()` in, `np.frombuffer` out): building Python lists of
pixels costs tens of milliseconds per 500x500 frame in rclpy, bytes cost well under one.
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from era_msgs.msg import AgentAction as AgentActionMsg
from era_msgs.msg import ObjectArray as ObjectArrayMsg
from era_msgs.msg import ObjectInfo
from era_msgs.msg import Observation as ObservationMsg
from era_msgs.msg import Reward as RewardMsg
from era_msgs.msg import SimState as SimStateMsg
from era_msgs.msg import SkillEntry
from era_msgs.msg import TaskInfo as TaskInfoMsg
from geometry_msgs.msg import Pose
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from era_ros.contract.action_space import Skill
from era_ros.contract.messages import (AgentAction, ObjectState, Observation, Reward, SimState, TaskInfo)


class ConversionError(ValueError):
    """A message that cannot be turned into its dataclass (e.g. an image whose size does not add up)."""


def header(stamp: Time | None = None, frame_id: str = "world") -> Header:
    return Header(stamp=stamp or Time(), frame_id=frame_id)


# --- images -----------------------------------------------------------------------------------------

def image_to_msg(image: np.ndarray, stamp: Time | None = None, frame_id: str = "camera") -> Image:
    """An H x W x 3 uint8 rgb array -> sensor_msgs/Image (rgb8)."""
    image = np.ascontiguousarray(image)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ConversionError(f"expected an HxWx3 uint8 rgb image, got {image.dtype} {image.shape}")
    h, w, _ = image.shape
    return Image(header=header(stamp, frame_id), height=h, width=w, encoding="rgb8", is_bigendian=0,
                 step=3 * w, data=image.tobytes())


def msg_to_image(msg: Image) -> np.ndarray:
    """sensor_msgs/Image (rgb8 or bgr8) -> H x W x 3 uint8 rgb array (a view, no pixel copy for rgb8)."""
    if msg.encoding not in ("rgb8", "bgr8"):
        raise ConversionError(f"unsupported image encoding '{msg.encoding}' (expected rgb8 or bgr8)")
    buf = np.frombuffer(msg.data, dtype=np.uint8)
    if msg.step < 3 * msg.width or buf.size != msg.step * msg.height:
        raise ConversionError(f"image data of {buf.size} bytes does not match {msg.height}x{msg.width} "
                              f"(step {msg.step})")
    image = buf.reshape(msg.height, msg.step)[:, :3 * msg.width].reshape(msg.height, msg.width, 3)
    return image[:, :, ::-1] if msg.encoding == "bgr8" else image


# --- objects -----------------------------------------------------------------------------------------

def object_to_msg(obj: ObjectState) -> ObjectInfo:
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in obj.position)
    (pose.orientation.x, pose.orientation.y, pose.orientation.z,
     pose.orientation.w) = (float(v) for v in obj.orientation)
    return ObjectInfo(name=obj.name, type=obj.type, color=obj.color, pose=pose,
                      grid=np.asarray(obj.grid, dtype=np.int32))


def msg_to_object(msg: ObjectInfo) -> ObjectState:
    p, q = msg.pose.position, msg.pose.orientation
    return ObjectState(name=msg.name, type=msg.type, color=msg.color, position=(p.x, p.y, p.z),
                       orientation=(q.x, q.y, q.z, q.w), grid=tuple(int(v) for v in msg.grid))


def objects_to_msg(episode_id: str, step: int, objects: list[ObjectState],
                   stamp: Time | None = None) -> ObjectArrayMsg:
    return ObjectArrayMsg(header=header(stamp), episode_id=episode_id, step=step,
                          objects=[object_to_msg(o) for o in objects])


# --- per-turn messages -------------------------------------------------------------------------------

def observation_to_msg(obs: Observation, stamp: Time | None = None) -> ObservationMsg:
    return ObservationMsg(header=header(stamp), episode_id=obs.episode_id, step=obs.step, level=obs.level,
                          instruction=obs.instruction, image=image_to_msg(obs.image, stamp),
                          objects=[object_to_msg(o) for o in obs.objects], feedback=obs.feedback,
                          last_action_valid=obs.last_action_valid, done=obs.done, success=obs.success)


def msg_to_observation(msg: ObservationMsg) -> Observation:
    return Observation(episode_id=msg.episode_id, step=msg.step, level=msg.level,
                       instruction=msg.instruction, image=msg_to_image(msg.image),
                       objects=[msg_to_object(o) for o in msg.objects], feedback=msg.feedback,
                       last_action_valid=msg.last_action_valid, done=msg.done, success=msg.success)


def task_info_to_msg(info: TaskInfo, stamp: Time | None = None) -> TaskInfoMsg:
    return TaskInfoMsg(header=header(stamp), episode_id=info.episode_id, level=info.level, suite=info.suite,
                       subset=info.subset, split=info.split, index=info.index, seed=info.seed,
                       task_type=info.task_type, instruction=info.instruction, max_steps=info.max_steps,
                       skills=[SkillEntry(id=s.id, name=s.name) for s in info.skills])


def msg_to_task_info(msg: TaskInfoMsg) -> TaskInfo:
    return TaskInfo(episode_id=msg.episode_id, level=msg.level, suite=msg.suite, subset=msg.subset,
                    split=msg.split, index=msg.index, seed=msg.seed, task_type=msg.task_type,
                    instruction=msg.instruction, max_steps=msg.max_steps,
                    skills=[Skill(id=s.id, name=s.name) for s in msg.skills])


def action_to_msg(action: AgentAction, stamp: Time | None = None) -> AgentActionMsg:
    return AgentActionMsg(header=header(stamp), episode_id=action.episode_id, step=action.step,
                          raw_text=action.raw_text, visual_description=action.visual_description,
                          reasoning_and_reflection=action.reasoning_and_reflection,
                          language_plan=action.language_plan, kind=action.kind, skill_id=action.skill_id,
                          skill_name=action.skill_name, vector=np.asarray(action.vector, dtype=np.float64),
                          parse_ok=action.parse_ok, parse_error=action.parse_error)


def msg_to_action(msg: AgentActionMsg) -> AgentAction:
    return AgentAction(episode_id=msg.episode_id, step=msg.step, raw_text=msg.raw_text, kind=msg.kind,
                       skill_id=msg.skill_id, skill_name=msg.skill_name,
                       vector=tuple(float(v) for v in msg.vector), parse_ok=msg.parse_ok,
                       parse_error=msg.parse_error, visual_description=msg.visual_description,
                       reasoning_and_reflection=msg.reasoning_and_reflection,
                       language_plan=msg.language_plan)


def sim_state_to_msg(state: SimState, stamp: Time | None = None) -> SimStateMsg:
    gripper = Pose()
    if state.gripper_position is not None:
        gripper.position.x, gripper.position.y, gripper.position.z = (float(v) for v in state.gripper_position)
        (gripper.orientation.x, gripper.orientation.y, gripper.orientation.z,
         gripper.orientation.w) = (float(v) for v in state.gripper_orientation)
    return SimStateMsg(header=header(stamp), episode_id=state.episode_id, step=state.step, level=state.level,
                       subgoals=list(state.subgoals), subgoals_satisfied=[bool(s) for s in state.subgoals_satisfied],
                       success=state.success, done=state.done, last_action_valid=state.last_action_valid,
                       held_object=state.held_object, has_gripper_pose=state.gripper_position is not None,
                       gripper_pose=gripper, target_objects=list(state.target_objects),
                       objects_left_to_right=[object_to_msg(o) for o in state.objects_left_to_right],
                       visual_description=state.visual_description)


def msg_to_sim_state(msg: SimStateMsg) -> SimState:
    p, q = msg.gripper_pose.position, msg.gripper_pose.orientation
    return SimState(episode_id=msg.episode_id, step=msg.step, level=msg.level, subgoals=list(msg.subgoals),
                    subgoals_satisfied=[bool(s) for s in msg.subgoals_satisfied], success=msg.success,
                    done=msg.done, last_action_valid=msg.last_action_valid, held_object=msg.held_object,
                    gripper_position=(p.x, p.y, p.z) if msg.has_gripper_pose else None,
                    gripper_orientation=(q.x, q.y, q.z, q.w), target_objects=list(msg.target_objects),
                    objects_left_to_right=[msg_to_object(o) for o in msg.objects_left_to_right],
                    visual_description=msg.visual_description)


def reward_to_msg(reward: Reward, stamp: Time | None = None) -> RewardMsg:
    return RewardMsg(header=header(stamp), episode_id=reward.episode_id, step=reward.step,
                     success=float(reward.success), subgoal=float(reward.subgoal),
                     behavior=float(reward.behavior), total=float(reward.total), done=reward.done,
                     detail=reward.detail)


def msg_to_reward(msg: RewardMsg) -> Reward:
    return Reward(episode_id=msg.episode_id, step=msg.step, success=msg.success, subgoal=msg.subgoal,
                  behavior=msg.behavior, total=msg.total, done=msg.done, detail=msg.detail)
