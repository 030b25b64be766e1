"""Run episodes of a namespaced graph from the outside: reset, then follow until done.

The runner does not act — an agent, expert or trainer node answers the observations. It is how the demo,
data collection and evaluation drive a graph, and it checks the contract as it goes: every observation and
reward must belong to the episode it started, with steps in order.
"""
from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from era_msgs.msg import Observation as ObservationMsg
from era_msgs.msg import Reward as RewardMsg
from era_msgs.srv import Reset
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from era_ros.contract import topics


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


def subset_summary(results: dict[str, list[EpisodeResult]]) -> dict[str, dict]:
    """Per subset: episodes, successes, success rate and mean return (what collect and eval report)."""
    return {subset: {"episodes": len(rs), "success": sum(r.success for r in rs),
                     "success_rate": sum(r.success for r in rs) / len(rs),
                     "mean_return": sum(r.total_reward for r in rs) / len(rs)} for subset, rs in results.items()}


def _join(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}" if namespace else name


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

    def wait_for_graph(self, timeout: float = 60.0, need_reward: bool = True, need_actor: bool = True) -> None:
        """Block until the driver's reset service and, if asked, an actor (agent, expert or trainer: whoever
        publishes `action`) subscribed to `observation` and a reward node subscribed to `sim_state` are up;
        an actor still loading its model is waited for."""
        deadline = time.monotonic() + timeout
        if not self.reset_client.wait_for_service(timeout_sec=timeout):
            raise EpisodeError(f"no reset service at {_join(self.namespace, topics.RESET)} after {timeout:.0f} s")
        needed = ([(topics.ACTION, topics.OBSERVATION)] if need_actor else []) + \
            ([(topics.REWARD, topics.SIM_STATE)] if need_reward else [])
        for publishes, reads in needed:
            while not self._a_node_publishes_and_reads(publishes, reads):
                if time.monotonic() > deadline:
                    raise EpisodeError(f"no node publishes {_join(self.namespace, publishes)} and reads "
                                       f"{_join(self.namespace, reads)} after {timeout:.0f} s")
                time.sleep(0.05)

    def _a_node_publishes_and_reads(self, publishes: str, reads: str) -> bool:
        def nodes(infos):
            return {(i.node_namespace, i.node_name) for i in infos}

        return bool(nodes(self.node.get_publishers_info_by_topic(_join(self.namespace, publishes)))
                    & nodes(self.node.get_subscriptions_info_by_topic(_join(self.namespace, reads))))

    def reset(self, subset: str, index: int, split: str = "eval", seed: int = 0, timeout: float = 60.0):
        """Reset through the service; the driver holds the first observation back until it has matched
        every reader of it this client's graph shows (the Reset handshake)."""
        request = Reset.Request(subset=subset, index=index, split=split, seed=seed, observation_subscribers=
                                self.node.count_subscribers(_join(self.namespace, topics.OBSERVATION)))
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

    def run_episodes(self, subsets: Sequence[str], episodes: int, split: str = "eval", first_index: int = 0,
                     on_episode: Callable[[EpisodeResult], None] | None = None) -> dict[str, list[EpisodeResult]]:
        """Episodes first_index .. first_index + episodes - 1 of each subset, in order; ``on_episode`` sees
        each result as it ends (progress lines), the return value groups them by subset."""
        results: dict[str, list[EpisodeResult]] = {}
        for subset in subsets:
            for index in range(first_index, first_index + episodes):
                result = self.run_episode(subset, index, split)
                results.setdefault(subset, []).append(result)
                if on_episode:
                    on_episode(result)
        return results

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
