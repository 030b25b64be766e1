"""Bags recorded from a live multi-process graph: readable after SIGINT by rosbags and by the independent
mcap reader, replayable into an agent node, and a corrupt bag is reported by name while others load."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from era_msgs.msg import AgentAction as AgentActionMsg
from era_msgs.msg import Observation as ObservationMsg
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.executors import SingleThreadedExecutor
from rosbags.highlevel import AnyReader

from era_ros.contract import convert, topics
from era_ros.bags.reader import BagError, read_bag, read_bags
from era_ros.bags.typestore import typestore
from era_ros.bags.recording import wait_for_recorder
from tests.integration.graph import running_graph

NS = "/bagtest"


def record_live(tmp: Path, ns: str = NS):
    """Two expert episodes recorded live by `era record` of the whole namespace, started before the graph
    and stopped with SIGINT: (bag, episode results, the recorder's exit code, its output)."""
    bag = tmp / "live"
    rec = subprocess.Popen([sys.executable, "-m", "era_ros.cli", "record", "-o", str(bag), "--namespace", ns,
                            "--json"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    nodes = [{"name": "sim_node", "executable": "era-expert-node", "parameters": {"suite": "low", "image_size": 64}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    with running_graph(tmp, nodes, namespace=ns) as client:
        wait_for_recorder(client)
        results = [client.run_episode("base", i) for i in range(2)]
        time.sleep(1.0)
    rec.send_signal(signal.SIGINT)
    out, _ = rec.communicate(timeout=60)
    return bag, results, rec.returncode, out


def shortfall(bag: Path, results, ns: str = NS) -> dict[str, int]:
    """The turn topics' messages the bag lacks against what the episode client saw (empty: none)."""
    counts = {}
    with AnyReader([bag], default_typestore=typestore()) as reader:
        for conn in reader.connections:
            counts[conn.topic.removeprefix(ns + "/")] = conn.msgcount
    steps = sum(r.steps for r in results)
    expected = {topics.OBSERVATION: steps + len(results),   # the reset's observation and one per turn
                topics.ACTION: steps, topics.REWARD: steps, topics.SIM_STATE: steps + len(results),
                topics.TASK_INFO: len(results)}
    return {topic: n - counts.get(topic, 0) for topic, n in expected.items() if counts.get(topic, 0) < n}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    return record_live(tmp_path_factory.mktemp("bags"))


def test_recorder_survives_sigint_with_a_readable_bag(recorded):
    bag, results, code, out = recorded
    assert code == 0 and "Traceback" not in out, out
    assert shortfall(bag, results) == {}
    steps = sum(r.steps for r in results)
    assert f'"{NS}/{topics.OBSERVATION}": {steps + len(results)}' in out   # the recorder's own report


@pytest.mark.slow
def test_twenty_live_recordings_each_hold_every_message(tmp_path):
    """The live recording above lost a whole topic 2 times in 7 (issue 45); twenty in a row must not."""
    lost = {}
    for run in range(20):
        bag, results, code, out = record_live(tmp_path / f"run{run}", ns=f"{NS}_{run}")
        assert code == 0, out
        if shortfall(bag, results, f"{NS}_{run}"):
            lost[run] = shortfall(bag, results, f"{NS}_{run}")
    print(f"[bags] {20 - len(lost)} of 20 live recordings complete; missing messages: {lost}")
    assert not lost


def test_independent_mcap_reader_decodes_the_live_bag(recorded):
    bag, results, _, _ = recorded
    (mcap_file,) = bag.glob("*.mcap")
    observations = []
    with open(mcap_file, "rb") as f:
        for _s, channel, _m, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if channel.topic == f"{NS}/{topics.OBSERVATION}":
                observations.append(msg)
    assert [o.episode_id for o in observations if o.step == 0] == [r.episode_id for r in results]
    assert all(o.image.width == 64 and len(bytes(o.image.data)) == 64 * 64 * 3 for o in observations)


def test_episodes_are_recovered_from_the_bag(recorded):
    bag, results, _, _ = recorded
    episodes = {e.episode_id: e for e in read_bag(bag)}
    assert set(episodes) == {r.episode_id for r in results}
    for r in results:
        ep = episodes[r.episode_id]
        assert ep.complete and ep.success == r.success and len(ep.turns()) == r.steps
        assert [t.reward.total for t in ep.turns()] == r.rewards
        assert ep.task.instruction == r.instruction


def test_replay_drives_an_agent_node_with_the_same_observations(recorded, tmp_path):
    bag, results, _, _ = recorded
    exe = str(Path(sys.executable).with_name("era-agent-node"))
    agent = subprocess.Popen([exe, "--ros-args", "-r", "__ns:=/replayed", "-p", "tiny_size:=xs",
                              "-p", "sampling.max_new_tokens:=16"], env={**os.environ, "ERA_HOME": str(tmp_path)},
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node("replay_probe", namespace="/replayed")
    seen, answers = [], []
    node.create_subscription(ObservationMsg, topics.OBSERVATION, seen.append, topics.READER_QOS[topics.OBSERVATION])
    node.create_subscription(AgentActionMsg, topics.ACTION, answers.append, topics.READER_QOS[topics.ACTION])
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 300
    while node.count_publishers("/replayed/action") == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)   # the agent publishes `action` once its model is loaded
    replay = subprocess.Popen([sys.executable, "-m", "era_ros.cli", "replay", str(bag), "--namespace", "/replayed",
                               "--topics", topics.OBSERVATION, topics.TASK_INFO, "--mode", "lockstep",
                               "--ack-timeout", "120", "--subscribers", "2"],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    want = [o for e in read_bag(bag) for o in sorted(e.observations.values(), key=lambda o: o.step)]
    answerable = [(o.episode_id, o.step) for o in want if not o.done]
    deadline = time.monotonic() + 600   # lock step: as slow as the agent on a busy machine, never lossy
    while time.monotonic() < deadline and (replay.poll() is None or len(answers) < len(answerable)):
        executor.spin_once(timeout_sec=0.1)
    out, _ = replay.communicate(timeout=30)
    node.destroy_node()
    rclpy.shutdown()
    agent.send_signal(signal.SIGINT)
    agent_log, _ = agent.communicate(timeout=60)
    assert replay.returncode == 0, out + agent_log
    got = [convert.msg_to_observation(m) for m in seen]
    assert [(o.episode_id, o.step) for o in got] == [(o.episode_id, o.step) for o in want]
    assert all(np.array_equal(a.image, b.image) and a.feedback == b.feedback for a, b in zip(got, want))
    assert sorted((a.episode_id, a.step) for a in answers) == sorted(answerable), agent_log


def test_corrupt_bag_is_named_and_others_still_load(recorded, tmp_path):
    bag, results, _, _ = recorded
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    (mcap_file,) = bag.glob("*.mcap")
    (broken / mcap_file.name).write_bytes(mcap_file.read_bytes()[: mcap_file.stat().st_size // 3])
    with pytest.raises(BagError, match=str(broken)):
        read_bag(broken)
    errors = []
    episodes = list(read_bags([broken, bag], errors))
    assert len(errors) == 1 and str(broken) in errors[0]
    assert {e.episode_id for e in episodes} == {r.episode_id for r in results}
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "bag", "info", str(broken), str(bag)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and str(broken) in out.stderr and "2 complete" in out.stdout
