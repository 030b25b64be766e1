"""Run episodes of a namespaced graph from the outside: reset, then follow until done.

The runner does not act — an agent, expert or trainer node answers the observations. It is how the demo,
data collection and evaluation drive a graph, and it checks the contract as it goes: every observation and
reward must belong to the episode it started, with steps in order.
"""
from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass, field

from era_msgs.msg import Observation as ObservationMsg
from era_msgs.msg import Reward as RewardMsg
from era_msgs.srv import Reset
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from era_ros import topics


class EpisodeError(RuntimeError):
    """The graph did not answer as the contract says (no reset service, a timeout, a broken sequence)."""


@dataclass
class EpisodeResult:
    episode_id: str
    subset: str
    index: int
    instruction: str
    success: bool
    steps: int
    rewards: list[float] = field(default_factory=list)            # r_t (total) per turn
    reward_terms: list[tuple[float, float, float]] = field(default_factory=list)  # (success, subgoal, behavior)
    feedback: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def total_reward(self) -> float:
        return float(sum(self.rewards))


def _join(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}" if namespace else name


DISCOVERY_SETTLE_S = 1.0  # margin for discovery between the driver's and the actor's participants (s)


class EpisodeClient:
    """A small node of its own, spun in a background thread, so callers can block on episodes."""

    def __init__(self, namespace: str = "", node_name: str = "episode_client"):
        self.namespace = namespace
        self.node = Node(node_name)
        self.observations: queue.Queue = queue.Queue()
        self.rewards: queue.Queue = queue.Queue()
        self.reset_client = self.node.create_client(Reset, _join(namespace, topics.RESET))
        self.node.create_subscription(ObservationMsg, _join(namespace, topics.OBSERVATION),
                                      self.observations.put, topics.QOS[topics.OBSERVATION])
        self.node.create_subscription(RewardMsg, _join(namespace, topics.REWARD), self.rewards.put,
                                      topics.QOS[topics.REWARD])
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # shutdown while spinning
            pass

    def wait_for_graph(self, timeout: float = 60.0, need_reward: bool = True) -> None:
        """Block until the driver's reset service, an actor (agent, expert or trainer: whoever publishes
        `action`) and, if asked, the reward node are up; an actor still loading its model is waited for."""
        deadline = time.monotonic() + timeout
        if not self.reset_client.wait_for_service(timeout_sec=timeout):
            raise EpisodeError(f"no reset service at {_join(self.namespace, topics.RESET)} after {timeout:.0f} s")
        needed = [topics.ACTION] + ([topics.REWARD] if need_reward else [])
        for name in needed:
            while self.node.count_publishers(_join(self.namespace, name)) == 0:
                if time.monotonic() > deadline:
                    raise EpisodeError(f"nothing publishes {_join(self.namespace, name)} after {timeout:.0f} s")
                time.sleep(0.05)
        # Seeing the actor's endpoints here does not mean the driver's participant has matched them yet, and
        # observations are not latched: without this pause the first observation of the first episode was
        # sometimes published before the agent's subscription was matched, and the episode stalled.
        time.sleep(DISCOVERY_SETTLE_S)

    def reset(self, subset: str, index: int, split: str = "eval", seed: int = 0, timeout: float = 60.0):
        request = Reset.Request(subset=subset, index=index, split=split, seed=seed)
        future = self.reset_client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise EpisodeError(f"reset {subset}/{index} timed out after {timeout:.0f} s")
            time.sleep(0.005)
        response = future.result()
        if not response.ok:
            raise EpisodeError(response.message)
        return response.observation

    def run_episode(self, subset: str, index: int, split: str = "eval", seed: int = 0,
                    turn_timeout: float = 120.0, with_rewards: bool = True) -> EpisodeResult:
        """Reset and follow the episode until its last observation (and last reward) arrive."""
        _drain(self.observations)
        _drain(self.rewards)
        start = time.monotonic()
        first = self.reset(subset, index, split, seed)
        episode = first.episode_id
        result = EpisodeResult(episode, subset, index, first.instruction, False, 0)
        last = first
        while not last.done:
            obs = self._next(self.observations, episode, turn_timeout, f"observation after step {last.step}")
            if obs.step <= last.step:  # the reset's own observation, also published on the topic
                continue
            if obs.step != last.step + 1:
                raise EpisodeError(f"episode {episode}: observation {obs.step} followed {last.step}")
            last = obs
            result.feedback.append(last.feedback)
        result.success, result.steps = bool(last.success), int(last.step)
        if with_rewards:
            while len(result.rewards) < result.steps:
                r = self._next(self.rewards, episode, turn_timeout, f"reward {len(result.rewards)}")
                result.rewards.append(r.total)
                result.reward_terms.append((r.success, r.subgoal, r.behavior))
        result.wall_s = time.monotonic() - start
        return result

    def _next(self, q: queue.Queue, episode: str, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while True:
            try:
                msg = q.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise EpisodeError(f"timed out after {timeout:.0f} s waiting for {what} of episode {episode} "
                                   f"(is the agent node running?)") from None
            if msg.episode_id == episode:
                return msg

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def _drain(q: queue.Queue) -> None:
    while not q.empty():
        q.get_nowait()
