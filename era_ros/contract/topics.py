"""The topic/service contract of one environment namespace, and the QoS each part needs.

Names are relative so `-r __ns:=/env0` puts a whole graph in its own namespace. The per-turn exchange
(observation, action, sim state, reward) is reliable: losing one message stalls an episode. Camera and
object topics are for viewers and recorders and use sensor-data QoS, as cameras do in ROS. Task info,
sim states, actions and rewards are durable (below).
"""
from __future__ import annotations

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)

OBSERVATION = "observation"
CAMERA = "camera/image_raw"
OBJECTS = "objects"
ACTION = "action"
SIM_STATE = "sim_state"
REWARD = "reward"
TASK_INFO = "task_info"
RESET = "reset"
TRAINING_STEP = "training_step"   # std_msgs/UInt32, latched: the trainer's update count (reward shaping limit)
DIAGNOSTICS = "diagnostics"       # diagnostic_msgs/DiagnosticArray: the agent's figures of each turn


def join(namespace: str, name: str) -> str:
    """A contract name inside ``namespace`` ("/env0" + "reward" -> "/env0/reward"); an empty namespace (or
    "/") leaves the name relative, so the node's own namespace (``-r __ns:=...``) applies."""
    namespace = namespace.rstrip("/")
    return f"{namespace}/{name}" if namespace else name

TURN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
SENSOR_QOS = qos_profile_sensor_data
# Durable (transient local): a reader that discovery matches late still receives the last DURABLE_DEPTH
# messages it missed. Task info needs it so late joiners learn the skill set; sim states, actions and
# rewards because a reader matched a moment after an episode started (the reward node by the agent's
# writer, say: participants discover each other pair by pair) would otherwise lose the first turns for
# good. The depth is longer than any episode (30 turns at the high level, 15 at the low), so however late
# in an episode the match comes, every turn of it is still there. Observations stay volatile: a late agent
# must not answer old turns. The driver instead holds the first observation back until it matched the
# readers the resetting client sees (the Reset handshake). The `training_step` counter is durable like
# task info, and so are the agent's per-turn diagnostics (an evaluation reads each turn's input tokens
# from them).
DURABLE_DEPTH = 100
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DURABLE_DEPTH,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def message_types():
    """Topic name -> message class of the contract (imported lazily: era_msgs needs the ROS libraries)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from era_msgs.msg import AgentAction, ObjectArray, Observation, Reward, SimState, TaskInfo
    from sensor_msgs.msg import Image

    return {OBSERVATION: Observation, CAMERA: Image, OBJECTS: ObjectArray, ACTION: AgentAction,
            SIM_STATE: SimState, REWARD: Reward, TASK_INFO: TaskInfo, DIAGNOSTICS: DiagnosticArray}


QOS = {OBSERVATION: TURN_QOS, CAMERA: SENSOR_QOS, OBJECTS: SENSOR_QOS, ACTION: LATCHED_QOS,
       SIM_STATE: LATCHED_QOS, REWARD: LATCHED_QOS, TASK_INFO: LATCHED_QOS, DIAGNOSTICS: LATCHED_QOS}


def reader_qos(writer: QoSProfile) -> QoSProfile:
    """The profile to read a topic written with ``writer``: a durable topic is read keeping every message.

    A keep-last reader's depth is shared by all the writers of its topic, so a burst from one writer (the
    fault suite's 20,000 stale actions) pushes another writer's message out before the executor takes it,
    and since the reader had acknowledged it, nobody sends it again. A keep-all reader holds each message
    until it is taken. The writers stay keep-last, so a slow reader never blocks them."""
    if writer.durability != DurabilityPolicy.TRANSIENT_LOCAL:
        return writer
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=writer.reliability, durability=writer.durability)


READER_QOS = {topic: reader_qos(qos) for topic, qos in QOS.items()}
