"""Parts of a running graph killed with SIGKILL (a crash, the OOM killer) and bad input on the wire: what
the rest of the graph does and what is lost. Real processes over DDS throughout; docs/results.md ("Faults and
bad input") has the table these tests measure. (The killed recorder is tests/era_ros/bags/test_recover.py.)"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import rclpy
from era_msgs.msg import AgentAction, Observation, Reward, TaskInfo

from era_ros.contract import topics
from era_ros.graph.episode_client import EpisodeError
from era_ros.graph.runner import GraphError
from era_ros.graph.spin_thread import SpinThread
from tests.integration.graph import running_graph

BIN = Path(sys.executable).parent
SIM = {"name": "sim_node", "executable": "era-sim-node", "parameters": {"suite": "low", "image_size": 64}}
EXPERT = {"name": "sim_node", "executable": "era-expert-node", "parameters": {"suite": "low", "image_size": 64}}
REWARD = {"name": "reward_node", "executable": "era-reward-node"}


class Node:
    """A node in a process of its own, its log lines kept as they come."""

    def __init__(self, executable: str, ns: str, *params: str, home: Path | None = None, ready: str = ""):
        cmd = [str(BIN / executable), "--ros-args", "-r", f"__ns:={ns}", *[a for p in params for a in ("-p", p)]]
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **({"ERA_HOME": str(home)} if home else {})}
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        self.lines: list[str] = []
        threading.Thread(target=lambda: self.lines.extend(iter(self.proc.stdout.readline, "")), daemon=True).start()
        if ready:
            self.wait_for(ready, 120)

    def wait_for(self, text: str, seconds: float, count: int = 1) -> None:
        end = time.monotonic() + seconds
        while sum(text in line for line in self.lines) < count:
            assert time.monotonic() < end and self.proc.poll() is None, f"no {text!r}:\n{''.join(self.lines)}"
            time.sleep(0.05)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()


class Probe:
    """An extra node of the test, spun in its own thread: what arrives on a topic, and a publisher."""

    def __init__(self, ns: str):
        self.node = rclpy.create_node("fault_probe", namespace=ns)
        self.got: dict[str, list] = {}
        self.spinner = SpinThread(self.node, name="fault_probe")

    def listen(self, msg_type, topic: str) -> list:
        self.got[topic] = []
        self.node.create_subscription(msg_type, topic, self.got[topic].append, topics.READER_QOS[topic])
        return self.got[topic]

    def offer_turn(self, episode_id: str, step: int, data: bytes = bytes(64 * 64 * 3)) -> None:
        """What a driver sends an agent: the task (latched, once), then a 64 x 64 rgb8 observation carrying
        `data` as its pixels, once an agent reads observations."""
        if not hasattr(self, "observations"):
            self.observations = self.node.create_publisher(Observation, topics.OBSERVATION, topics.QOS[topics.OBSERVATION])
            task = self.node.create_publisher(TaskInfo, topics.TASK_INFO, topics.QOS[topics.TASK_INFO])
            end = time.monotonic() + 30
            while self.observations.get_subscription_count() == 0 and time.monotonic() < end:
                time.sleep(0.05)
            task.publish(TaskInfo(episode_id=episode_id, level="low", instruction="stack the cubes", max_steps=15))
        frame = Observation(episode_id=episode_id, step=step, level="low", instruction="stack the cubes")
        frame.image.width, frame.image.height, frame.image.step, frame.image.encoding = 64, 64, 192, "rgb8"
        frame.image.data = data
        self.observations.publish(frame)

    def close(self):
        self.spinner.close()


@pytest.fixture(autouse=True)
def ros():
    """One rclpy context for the test's probe and episode client (running_graph then leaves it alone)."""
    rclpy.init()
    yield
    rclpy.try_shutdown()


def launched_pid(tmp_path: Path, ns: str, name: str) -> int:
    log = (tmp_path / f"graph{ns.replace('/', '_')}.log").read_text()
    return int(re.search(rf"started {name} \(pid (\d+)\)", log).group(1))


def test_a_killed_agent_is_named_by_the_episode_client_and_a_restarted_one_finishes_the_next_episode(tmp_path):
    ns = "/f_agent"
    agent_args = ("tiny_size:=xs", "sampling.max_new_tokens:=8")
    agents = [Node("era-agent-node", ns, *agent_args, home=tmp_path, ready="policy loaded")]
    try:
        with running_graph(tmp_path, [SIM, REWARD], namespace=ns) as client:
            def kill_after_two_turns():
                agents[0].wait_for("tokens in", 120, count=2)
                agents[0].proc.kill()
            killer = threading.Thread(target=kill_after_two_turns)
            killer.start()
            with pytest.raises(EpisodeError, match=r"waiting for observation after step \d+ of episode low-base-eval-0") as err:
                client.run_episode("base", 0, turn_timeout=8)
            killer.join()
            lost_after = int(re.search(r"after step (\d+)", str(err.value)).group(1))
            assert lost_after >= 1 and agents[0].proc.wait() == -signal.SIGKILL
            # The killed agent's reader stays in discovery until its DDS lease expires, so the reset handshake
            # would count it as one of the readers to wait for: reset only once the client sees the new one too.
            readers = client.node.count_subscribers(f"{ns}/{topics.OBSERVATION}")
            agents.append(Node("era-agent-node", ns, *agent_args, home=tmp_path, ready="policy loaded"))
            end = time.monotonic() + 30
            while client.node.count_subscribers(f"{ns}/{topics.OBSERVATION}") <= readers and time.monotonic() < end:
                time.sleep(0.05)
            result = client.run_episode("base", 1, turn_timeout=60)
    finally:
        for agent in agents:
            agent.stop()
    assert result.steps == 15 and len(result.rewards) == 15   # the untrained agent: 15 refused turns
    print(f"[fault] agent killed after turn {lost_after}: {err.value}; next episode {result.steps} turns, "
          f"{len(result.rewards)} rewards")


def test_a_killed_sim_node_is_reported_by_the_launcher_and_a_relaunched_graph_continues(tmp_path):
    ns = "/f_sim"
    with pytest.raises(GraphError) as err:
        with running_graph(tmp_path / "first", [EXPERT, REWARD], namespace=ns) as client:
            before = client.run_episode("base", 0)
            os.kill(launched_pid(tmp_path / "first", ns, "sim_node"), signal.SIGKILL)
            start = time.monotonic()
            with pytest.raises(GraphError) as stopped:   # the client watches the launcher: no timeout to wait for
                client.reset("base", 1, timeout=60)
            waited = time.monotonic() - start
            assert waited < 15 and "node 'sim_node' failed with exit code -9" in str(stopped.value).splitlines()[0]
    assert "node 'sim_node' failed with exit code -9; stopping the graph" in str(err.value), str(err.value)
    # A participant that saw the killed node keeps its endpoints until the DDS lease expires, and a reset
    # sent to that stale server is lost: the relaunched graph is driven by a fresh client, as a new
    # process would be (docs/results.md, "Faults and bad input").
    rclpy.shutdown()
    rclpy.init()
    with running_graph(tmp_path / "second", [EXPERT, REWARD], namespace=ns) as client:
        after = client.run_episode("base", 0)
    assert after.success and (after.steps, after.rewards) == (before.steps, before.rewards)
    print(f"[fault] sim node killed: the reset in flight ended after {waited:.1f} s with "
          f"\"{str(stopped.value).splitlines()[0]}\"; relaunched: {after.steps} turns, rewards as before")


def test_a_restarted_reward_node_attributes_every_reward_to_its_own_episode(tmp_path):
    ns = "/f_reward"
    reward = Node("era-reward-node", ns)
    probe = Probe(ns)
    rewards = probe.listen(Reward, topics.REWARD)

    def wait_for_rewards(episode: str, count: int) -> None:
        end = time.monotonic() + 60
        while (got := sum(r.episode_id == episode for r in rewards)) < count and time.monotonic() < end:
            time.sleep(0.05)
        assert got >= count, f"{got} of {count} rewards of {episode} reached the probe:\n{''.join(reward.lines)}"

    try:
        with running_graph(tmp_path, [EXPERT], namespace=ns) as client:
            first = client.run_episode("base", 0)
            reward.proc.kill()
            reward.proc.wait()
            reward = Node("era-reward-node", ns)
            wait_for_rewards(first.episode_id, 2 * first.steps)   # it read the latched turns again and re-sent them
            again = client.run_episode("base", 0)
            other = client.run_episode("base", 1)
            wait_for_rewards(other.episode_id, other.steps)       # the probe is a reader of its own
    finally:
        reward.stop()
        probe.close()
    assert again.rewards == first.rewards and len(other.rewards) == other.steps
    by_episode: dict[str, dict[int, set]] = {}
    for r in rewards:
        by_episode.setdefault(r.episode_id, {}).setdefault(r.step, set()).add(round(r.total, 9))
    assert set(by_episode) == {first.episode_id, again.episode_id, other.episode_id}
    for result in (first, again, other):
        steps = by_episode[result.episode_id]
        assert sorted(steps) == list(range(result.steps))          # no step of another episode's
        assert [s.pop() for _, s in sorted(steps.items()) if len(s) == 1] == result.rewards   # re-sent = same
    resent = len(rewards) - sum(r.steps for r in (first, again, other))
    print(f"[fault] reward node restarted: {len(rewards)} rewards for {sum(r.steps for r in (first, again, other))} "
          f"turns ({resent} re-sent from the latched turns, each with its own episode and value)")


def test_an_observation_with_a_broken_image_gets_an_unusable_action_and_the_agent_stays_up(tmp_path):
    ns = "/f_image"
    agent = Node("era-agent-node", ns, "tiny_size:=xs", "sampling.max_new_tokens:=8", home=tmp_path, ready="policy loaded")
    probe = Probe(ns)
    answers = probe.listen(AgentAction, topics.ACTION)
    try:
        probe.offer_turn("bad-image", 0, bytes(100))     # not 64 x 64 x 3
        end = time.monotonic() + 10
        while not answers and time.monotonic() < end:
            time.sleep(0.05)
        probe.offer_turn("bad-image", 1)
        end = time.monotonic() + 60
        while len(answers) < 2 and time.monotonic() < end:
            time.sleep(0.05)
    finally:
        probe.close()
    assert agent.proc.poll() is None, "".join(agent.lines)
    agent.stop()
    first, second = answers[0], answers[1]
    assert (first.step, first.parse_ok, first.kind) == (0, False, "none")
    assert "unusable observation: image data of 100 bytes does not match 64x64" in first.parse_error
    assert any("bad-image/0: unusable observation" in line for line in agent.lines)
    assert second.step == 1 and "unusable observation" not in second.parse_error   # the model answered it


STORM = """
import sys, time, rclpy
from era_msgs.msg import AgentAction
from era_ros.contract import topics
ns, episode, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
rclpy.init()
node = rclpy.create_node("storm", namespace=ns)
pub = node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
end = time.monotonic() + 30
while pub.get_subscription_count() < 2 and time.monotonic() < end:
    time.sleep(0.01)
for i in range(count):   # the last episode's steps and another episode's: all stale
    pub.publish(AgentAction(episode_id=episode if i % 2 else "no-such-episode", step=i % 15, kind="none"))
    if i == 2000:   # the episode starts inside the flood, not before its first message has arrived
        print("storm", flush=True)
print("sent", count, flush=True)
time.sleep(2.0)
"""


def test_a_storm_of_stale_actions_changes_nothing_in_the_episode(tmp_path):
    ns = "/f_storm"
    with running_graph(tmp_path, [EXPERT, REWARD], namespace=ns) as client:
        calm = client.run_episode("base", 0)
        storm = subprocess.Popen([sys.executable, "-c", STORM, ns, calm.episode_id, "20000"], stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True)
        assert storm.stdout.readline().strip() == "storm"
        stormy = client.run_episode("base", 0)
        out, _ = storm.communicate(timeout=120)
    assert "sent 20000" in out, out
    assert (stormy.success, stormy.steps, stormy.rewards) == (calm.success, calm.steps, calm.rewards)
    log = (tmp_path / f"graph{ns.replace('/', '_')}.log").read_text()
    # The driver logs a turn's first stale action, and their count when the next turn begins if more than one
    # came (a loaded machine may deliver just one of the flood): a lower bound on what reached it.
    turns = len(re.findall(r"stale action for \S+ ignored", log))
    counts = [int(n) for n in re.findall(r"(\d+) stale actions ignored", log)]
    ignored = turns - len(counts) + sum(counts)
    assert ignored > 0, log[-2000:]
    print(f"[fault] 20000 stale actions sent, at least {ignored} reached the driver and were ignored; episode "
          f"unchanged ({stormy.steps} turns)")
