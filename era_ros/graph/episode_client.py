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

from diagnostic_msgs.msg import DiagnosticArray
from era_msgs.msg import AgentAction as AgentActionMsg
from era_msgs.msg import Observation as ObservationMsg
from era_msgs.msg import Reward as RewardMsg
from era_msgs.msg import SimState as SimStateMsg
from era_msgs.srv import Reset
from rclpy.node import Node

from era_ros.contract import topics
from era_ros.graph.spin_thread import SpinThread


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
    invalid: int = 0            # turns the driver refused (last_action_valid false), unparsable ones included
    unparsable: int = 0         # turns whose action had parse_ok false
    subgoals: int = 0           # subgoal predicates of the task (0: the driver reports none)
    subgoals_reached: int = 0   # of them, those satisfied at any step of the episode
    prompt_tokens: list[int] = field(default_factory=list)   # the agent's input tokens per turn (its diagnostics)
    frames: list = field(default_factory=list, repr=False)   # kept frames: (rgb image, action msg) per turn
    namespace: str = ""         # the graph that played it

    @property
    def total_reward(self) -> float:
        return float(sum(self.rewards))

    @property
    def progress(self) -> float:
        """Task progress: the fraction of the task's subgoals reached; success alone where it has none."""
        return 1.0 if self.success else self.subgoals_reached / self.subgoals if self.subgoals else 0.0

    def record(self) -> dict:
        """One JSON-ready line of the per-episode log (frames left out)."""
        return {"episode_id": self.episode_id, "subset": self.subset, "index": self.index,
                "instruction": self.instruction, "success": self.success, "steps": self.steps,
                "progress": self.progress, "return": self.total_reward, "rewards": self.rewards,
                "invalid": self.invalid, "unparsable": self.unparsable, "prompt_tokens": self.prompt_tokens,
                "feedback": self.feedback, "wall_s": self.wall_s}


def subset_summary(results: dict[str, list[EpisodeResult]]) -> dict[str, dict]:
    """Per subset: episodes, successes, success rate, mean return, task progress, mean steps, the share of
    turns refused and unparsable, and input tokens per turn (None when no agent reported them)."""
    def summary(rs: list[EpisodeResult]) -> dict:
        turns = max(1, sum(r.steps for r in rs))
        tokens = [t for r in rs for t in r.prompt_tokens]
        return {"episodes": len(rs), "success": sum(r.success for r in rs),
                "success_rate": sum(r.success for r in rs) / len(rs),
                "mean_return": sum(r.total_reward for r in rs) / len(rs),
                "progress": sum(r.progress for r in rs) / len(rs), "mean_steps": sum(r.steps for r in rs) / len(rs),
                "invalid_rate": sum(r.invalid for r in rs) / turns,
                "unparsable_rate": sum(r.unparsable for r in rs) / turns,
                "input_tokens": sum(tokens) / len(tokens) if tokens else None}

    return {subset: summary(rs) for subset, rs in results.items()}



class EpisodeClient:
    """A small node of its own, spun in a background thread, so callers can block on episodes."""

    def __init__(self, namespace: str = "", node_name: str = "episode_client"):
        self.namespace = namespace
        self.node = Node(node_name)
        self.observations: queue.Queue = queue.Queue()
        self.rewards: queue.Queue = queue.Queue()
        self.actions: queue.Queue = queue.Queue()
        self.sim_states: queue.Queue = queue.Queue()
        self.diagnostics: queue.Queue = queue.Queue()
        self.reset_client = self.node.create_client(Reset, topics.join(namespace, topics.RESET))
        self.node.create_subscription(ObservationMsg, topics.join(namespace, topics.OBSERVATION),
                                      self.observations.put, topics.READER_QOS[topics.OBSERVATION])
        self.node.create_subscription(RewardMsg, topics.join(namespace, topics.REWARD), self.rewards.put,
                                      topics.READER_QOS[topics.REWARD])
        self.node.create_subscription(AgentActionMsg, topics.join(namespace, topics.ACTION), self.actions.put,
                                      topics.READER_QOS[topics.ACTION])
        self.node.create_subscription(SimStateMsg, topics.join(namespace, topics.SIM_STATE), self.sim_states.put,
                                      topics.READER_QOS[topics.SIM_STATE])
        self.node.create_subscription(DiagnosticArray, topics.join(namespace, topics.DIAGNOSTICS),
                                      self._on_diagnostics, topics.READER_QOS[topics.DIAGNOSTICS])
        self.spinner = SpinThread(self.node, name="episode_client")
        # Checks that raise when a part the episodes depend on has died (the graph's launcher, a recorder),
        # run while the client waits, so that a dead part ends the run within a second, not at a timeout.
        self.watchers: list[Callable[[], None]] = []

    def check(self) -> None:
        for watch in self.watchers:
            watch()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        """Keep the agent's per-turn statuses as (episode_id, step, values) with the ids up front."""
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if "episode_id" in values:
                self.diagnostics.put(TurnStats(values["episode_id"], int(values.get("step", -1)), values))

    def wait_for_graph(self, timeout: float = 60.0, need_reward: bool = True, need_actor: bool = True) -> None:
        """Block until the driver's reset service and, if asked, an actor (agent, expert or trainer: whoever
        publishes `action`) subscribed to `observation` and a reward node subscribed to `sim_state` are up;
        an actor still loading its model is waited for."""
        deadline = time.monotonic() + timeout
        if not self.reset_client.wait_for_service(timeout_sec=timeout):
            raise EpisodeError(f"no reset service at {topics.join(self.namespace, topics.RESET)} after {timeout:.0f} s")
        needed = ([(topics.ACTION, topics.OBSERVATION)] if need_actor else []) + \
            ([(topics.REWARD, topics.SIM_STATE)] if need_reward else [])
        for publishes, reads in needed:
            while not self._a_node_publishes_and_reads(publishes, reads):
                if time.monotonic() > deadline:
                    raise EpisodeError(f"no node publishes {topics.join(self.namespace, publishes)} and reads "
                                       f"{topics.join(self.namespace, reads)} after {timeout:.0f} s")
                time.sleep(0.05)

    def _a_node_publishes_and_reads(self, publishes: str, reads: str) -> bool:
        def nodes(infos):
            return {(i.node_namespace, i.node_name) for i in infos}

        return bool(nodes(self.node.get_publishers_info_by_topic(topics.join(self.namespace, publishes)))
                    & nodes(self.node.get_subscriptions_info_by_topic(topics.join(self.namespace, reads))))

    def reset(self, subset: str, index: int, split: str = "eval", seed: int = 0, timeout: float = 60.0):
        """Reset through the service; the driver holds the first observation back until it has matched
        every reader of it this client's graph shows (the Reset handshake)."""
        request = Reset.Request(subset=subset, index=index, split=split, seed=seed, observation_subscribers=
                                self.node.count_subscribers(topics.join(self.namespace, topics.OBSERVATION)))
        future = self.reset_client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done():
            self.check()
            if time.monotonic() > deadline:
                raise EpisodeError(f"reset {subset}/{index} timed out after {timeout:.0f} s")
            time.sleep(0.005)
        response = future.result()
        if not response.ok:
            raise EpisodeError(response.message)
        return response.observation

    def run_episode(self, subset: str, index: int, split: str = "eval", seed: int = 0,
                    turn_timeout: float = 120.0, with_rewards: bool = True, with_stats: bool = False,
                    keep_frames: bool = False) -> EpisodeResult:
        """Reset and follow the episode until its last observation (and last reward) arrive; then take
        its actions and sim states for the unparsable count and task progress, with ``with_stats`` the
        agent node's input tokens per turn, and with ``keep_frames`` every frame beside its action."""
        for q in (self.observations, self.rewards, self.actions, self.sim_states, self.diagnostics):
            _drain(q)
        start = time.monotonic()
        first = self.reset(subset, index, split, seed)
        episode = first.episode_id
        result = EpisodeResult(episode, subset, index, first.instruction, False, 0, namespace=self.namespace)
        observations = [first]
        while not observations[-1].done:
            last = observations[-1]
            obs = self._next(self.observations, episode, turn_timeout, f"observation after step {last.step}")
            if obs.step <= last.step:  # the reset's own observation, also published on the topic
                continue
            if obs.step != last.step + 1:
                raise EpisodeError(f"episode {episode}: observation {obs.step} followed {last.step}")
            observations.append(obs)
            result.feedback.append(obs.feedback)
            result.invalid += not obs.last_action_valid
        result.success, result.steps = bool(observations[-1].success), int(observations[-1].step)
        if with_rewards:
            rewards = self._per_step(self.rewards, episode, range(result.steps), turn_timeout, "reward of step")
            result.rewards = [rewards[t].total for t in range(result.steps)]
            result.reward_terms = [(rewards[t].success, rewards[t].subgoal, rewards[t].behavior)
                                   for t in range(result.steps)]
        actions = self._per_step(self.actions, episode, range(result.steps), turn_timeout, "action")
        result.unparsable = sum(not a.parse_ok for a in actions.values())
        states = self._per_step(self.sim_states, episode, range(result.steps + 1), turn_timeout, "sim state")
        reached = [any(s.subgoals_satisfied[i] for s in states.values() if len(s.subgoals_satisfied) > i)
                   for i in range(len(states[0].subgoals))]
        result.subgoals, result.subgoals_reached = len(reached), sum(reached)
        if with_stats:
            stats = self._per_step(self.diagnostics, episode, range(result.steps), turn_timeout, "agent diagnostics")
            result.prompt_tokens = [int(stats[t].values.get("prompt_tokens", 0)) for t in range(result.steps)]
        if keep_frames:
            result.frames = [(obs.image, actions.get(obs.step)) for obs in observations]
        result.wall_s = time.monotonic() - start
        return result

    def _per_step(self, q: queue.Queue, episode: str, steps: range, timeout: float, what: str) -> dict:
        """The first message of `episode` for each of `steps` (durable topics can repeat one)."""
        got: dict = {}
        while not set(steps) <= got.keys():
            msg = self._next(q, episode, timeout, f"{what} {min(set(steps) - got.keys())}")
            got.setdefault(msg.step, msg)
        return got

    def run_episodes(self, subsets: Sequence[str], episodes: int, split: str = "eval", first_index: int = 0,
                     on_episode: Callable[[EpisodeResult], None] | None = None) -> dict[str, list[EpisodeResult]]:
        """Episodes first_index .. first_index + episodes - 1 of each subset, in order; ``on_episode`` sees
        each result as it ends (progress lines), the return value groups them by subset."""
        return run_spread([self], subsets, episodes, split, first_index, on_episode)

    def _next(self, q: queue.Queue, episode: str, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while True:
            self.check()
            try:
                msg = q.get(timeout=min(0.5, max(0.0, deadline - time.monotonic())))
            except queue.Empty:
                if time.monotonic() < deadline:
                    continue
                raise EpisodeError(f"timed out after {timeout:.0f} s waiting for {what} of episode {episode} "
                                   f"(is the agent node running?)") from None
            if msg.episode_id == episode:
                return msg

    def close(self) -> None:
        self.spinner.close()


@dataclass
class TurnStats:
    """One turn's diagnostics from the agent node (docs/interfaces.md, `diagnostics`)."""
    episode_id: str
    step: int
    values: dict[str, str]


def run_spread(clients: Sequence[EpisodeClient], subsets: Sequence[str], episodes: int, split: str = "eval",
               first_index: int = 0, on_episode: Callable[[EpisodeResult], None] | None = None,
               **episode_options) -> dict[str, list[EpisodeResult]]:
    """The episodes of each subset, shared out among the clients' graphs (one thread per graph, each
    taking the next episode when its last one ends); grouped by subset in episode order, so the result
    does not depend on how many graphs ran them. The first error of any graph is raised after the others
    finished their episode in hand."""
    jobs: queue.Queue = queue.Queue()
    for subset in subsets:
        for index in range(first_index, first_index + episodes):
            jobs.put((subset, index))
    done: dict[tuple[str, int], EpisodeResult] = {}
    errors: list[BaseException] = []
    lock = threading.Lock()

    def work(client: EpisodeClient) -> None:
        while not errors:
            try:
                subset, index = jobs.get_nowait()
            except queue.Empty:
                return
            try:
                result = client.run_episode(subset, index, split, **episode_options)
            except BaseException as exc:   # raised below, in the caller's thread
                errors.append(exc)
                return
            with lock:
                done[subset, index] = result
                if on_episode:
                    on_episode(result)

    threads = [threading.Thread(target=work, args=(c,), daemon=True) for c in clients]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return {subset: [done[subset, i] for i in range(first_index, first_index + episodes)] for subset in subsets}


def _drain(q: queue.Queue) -> None:
    while not q.empty():
        q.get_nowait()
