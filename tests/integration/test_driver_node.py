"""The sim node refuses bad actions with clear feedback, ignores stale ones, and keeps running."""
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from era_msgs.msg import Observation as ObservationMsg
from era_msgs.srv import Reset
from rclpy.executors import SingleThreadedExecutor

from era_ros.contract import convert, topics
from era_ros.contract.messages import KIND_SKILL, KIND_VECTOR, AgentAction

NS = "/driver_test"


@pytest.fixture(scope="module", params=["low", "high"])
def sim(request):
    exe = str(Path(sys.executable).with_name("era-sim-node"))
    proc = subprocess.Popen([exe, "--ros-args", "-r", f"__ns:={NS}", "-p", f"suite:={request.param}",
                             "-p", "image_size:=48"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node("driver_probe", namespace=NS)
    observations = []
    node.create_subscription(ObservationMsg, topics.OBSERVATION, observations.append,
                             topics.READER_QOS[topics.OBSERVATION])
    pub = node.create_publisher(topics.message_types()[topics.ACTION], topics.ACTION, topics.QOS[topics.ACTION])
    client = node.create_client(Reset, topics.RESET)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    assert client.wait_for_service(timeout_sec=60)
    yield request.param, node, pub, client, executor, observations
    node.destroy_node()
    rclpy.shutdown()
    proc.terminate()
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0 and "Traceback" not in out, out


def reset(sim, subset="base", index=0):
    _, node, _, client, executor, observations = sim
    future = client.call_async(Reset.Request(subset=subset, index=index, split="eval"))
    executor.spin_until_future_complete(future, timeout_sec=60)
    observations.clear()
    return future.result()


def send(sim, action: AgentAction, expect_reply=True, timeout=30.0):
    _, node, pub, _, executor, observations = sim
    before = len(observations)
    pub.publish(convert.action_to_msg(action))
    deadline = time.monotonic() + (timeout if expect_reply else 2.0)
    while len(observations) == before and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return observations[-1] if len(observations) > before else None


def vector(episode, step, values, parse_ok=True, error=""):
    return AgentAction(episode, step, "raw", KIND_VECTOR, vector=tuple(values), parse_ok=parse_ok, parse_error=error)


def test_bad_actions_get_feedback_and_count_as_steps(sim):
    level = sim[0]
    response = reset(sim)
    assert response.ok
    ep = response.observation.episode_id
    cases = [vector(ep, 0, [0] * 7, parse_ok=False, error="missing_action: no action block"),
             vector(ep, 1, [130, 50, 20, 0, 60, 60, 1]) if level == "low" else
             AgentAction(ep, 1, "raw", KIND_SKILL, skill_id=10_000, skill_name="fly", parse_ok=True),
             vector(ep, 2, [math.nan, 50, 20, 0, 60, 60, 1]) if level == "low" else
             AgentAction(ep, 2, "raw", KIND_SKILL, skill_id=0, skill_name="not the name of skill 0", parse_ok=True),
             AgentAction(ep, 3, "raw", KIND_SKILL if level == "low" else KIND_VECTOR, skill_id=0, skill_name="x",
                         parse_ok=True)]
    expected = ["could not be parsed: missing_action", "out of range" if level == "low" else "not in the skill set",
                "not a finite number" if level == "low" else "not 'not the name of skill 0'", "expects a"]
    for i, (action, words) in enumerate(zip(cases, expected)):
        obs = send(sim, action)
        assert obs is not None, f"no answer to bad action {i}"
        assert obs.step == i + 1 and not obs.last_action_valid
        assert obs.feedback.startswith("Last action is invalid.") and words in obs.feedback, obs.feedback


def test_stale_and_foreign_actions_are_ignored(sim):
    response = reset(sim, index=1)
    ep = response.observation.episode_id
    assert send(sim, vector("some-other-episode", 0, [50] * 6 + [1]), expect_reply=False) is None
    assert send(sim, vector(ep, 5, [50] * 6 + [1]), expect_reply=False) is None
    obs = send(sim, vector(ep, 0, [0] * 7, parse_ok=False, error="empty: the output is empty"))
    assert obs is not None and obs.step == 1          # the node is still serving this episode


def test_reset_of_unknown_episode_is_refused(sim):
    bad = reset(sim, subset="no_such_subset")
    assert not bad.ok and "unknown subset" in bad.message
    assert reset(sim).ok                              # and the node carries on


def test_step_limit_ends_the_episode_and_later_actions_are_ignored(sim):
    response = reset(sim, index=2)
    ep = response.observation.episode_id
    obs, step = None, 0
    while obs is None or not obs.done:
        obs = send(sim, vector(ep, step, [0] * 7, parse_ok=False, error="empty: the output is empty"))
        assert obs is not None
        step += 1
    assert obs.step == (15 if sim[0] == "low" else 30) and not obs.success
    assert send(sim, vector(ep, step, [0] * 7, parse_ok=False, error="x"), expect_reply=False) is None
