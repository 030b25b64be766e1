"""Every era_msgs message crosses a real process boundary over DDS and decodes to what was sent."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from era_msgs.srv import Reset
from rclpy.executors import SingleThreadedExecutor

from era_ros.contract import convert, topics
from tests.era_ros import samples

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def received():
    proc = subprocess.Popen([sys.executable, "-m", "tests.era_ros.contract.sample_publisher"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node("transport_test")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    types = topics.message_types()
    wanted = {topics.OBSERVATION: types[topics.OBSERVATION], topics.CAMERA: types[topics.CAMERA],
              topics.OBJECTS: types[topics.OBJECTS], topics.TASK_INFO: types[topics.TASK_INFO],
              topics.SIM_STATE: types[topics.SIM_STATE], topics.REWARD: types[topics.REWARD],
              "action_skill": types[topics.ACTION], "action_vector": types[topics.ACTION]}
    got = {}
    for t, cls in wanted.items():
        node.create_subscription(cls, t, lambda m, t=t: got.setdefault(t, m), topics.READER_QOS.get(t, topics.TURN_QOS))
    client = node.create_client(Reset, topics.RESET)
    deadline = time.monotonic() + 60
    while len(got) < len(wanted) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(Reset.Request(task_id="", subset="spatial", index=7, split="train", seed=99))
    executor.spin_until_future_complete(future, timeout_sec=10)
    got["reset"] = future.result()
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=20)
    got["child_exit"] = (proc.returncode, out)
    node.destroy_node()
    rclpy.shutdown()
    return got


def test_all_topics_arrive(received):
    missing = {topics.OBSERVATION, topics.CAMERA, topics.OBJECTS, topics.TASK_INFO, topics.SIM_STATE,
               topics.REWARD, "action_skill", "action_vector", "reset"} - received.keys()
    assert not missing


def test_observation_with_224_image_intact(received):
    obs = convert.msg_to_observation(received[topics.OBSERVATION])
    want = samples.observation()
    assert obs.image.shape == (224, 224, 3)
    assert np.array_equal(obs.image, want.image)
    obs.image = want.image = None
    assert obs == want


def test_camera_and_objects_intact(received):
    assert np.array_equal(convert.msg_to_image(received[topics.CAMERA]), samples.image())
    assert [convert.msg_to_object(o) for o in received[topics.OBJECTS].objects] == samples.objects()


def test_float64_vector_and_strings_intact(received):
    vec = convert.msg_to_action(received["action_vector"])
    assert vec == samples.vector_action()
    assert isinstance(received["action_vector"].vector, np.ndarray) and received["action_vector"].vector.dtype == np.float64
    assert convert.msg_to_action(received["action_skill"]) == samples.skill_action()


def test_task_info_sim_state_reward_intact(received):
    assert convert.msg_to_task_info(received[topics.TASK_INFO]) == samples.task_info()
    assert convert.msg_to_sim_state(received[topics.SIM_STATE]) == samples.sim_state()
    assert convert.msg_to_reward(received[topics.REWARD]) == samples.reward()


def test_reset_service_round_trip(received):
    response = received["reset"]
    assert response.ok and response.message == "spatial/7/train/99"
    assert convert.msg_to_observation(response.observation).instruction == samples.observation().instruction


def test_sigint_exits_cleanly(received):
    code, out = received["child_exit"]
    assert code == 0, out
    assert "Traceback" not in out
