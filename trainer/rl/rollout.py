"""PPO rollouts over the ROS graph: the trainer plays the agent's part in N environment namespaces.

Each namespace has its own sim (or robot) node and reward node, in their own processes, possibly on other
hosts with the same ROS_DOMAIN_ID: DDS is the rollout transport. The trainer holds the policy itself,
because PPO needs the exact tokens it sampled and their log-probs. Every environment whose observation is
waiting gets its turn in one batched generate call, so one forward per token serves all of them. The
prompts come from era_ros.agent_framework.turn_prompt, the builder the agent node uses, so a deployed
agent sees exactly what it was trained on.

Per turn a TurnRecord keeps the model input (the prompt), the sampled token ids and their log-probs
(never re-tokenized from text), the reward components from the reward node, and done / truncated.
"""
from __future__ import annotations

import contextlib
import dataclasses
import queue
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from era_msgs.msg import Observation as ObservationMsg
from era_msgs.msg import Reward as RewardMsg
from era_msgs.msg import TaskInfo as TaskInfoMsg
import rclpy
import torch
from rclpy.node import Node
from std_msgs.msg import UInt32

from agent_node.policy import Generation, Prompt, SamplingOptions
from era_ros.agent_framework.context import ContextConfig
from era_ros.agent_framework.response import parse_response, to_agent_action
from era_ros.agent_framework.turn_prompt import TurnPrompts
from era_ros.contract import convert, topics
from era_ros.contract.messages import AgentAction, Observation, TaskInfo
from era_ros.graph.action_resend import RESEND_S, ActionResender
from era_ros.graph.episode_client import EpisodeClient, EpisodeError
from era_ros.graph.runner import GraphError, init_rclpy, running_graph
from era_ros.graph.spin_thread import SpinThread


@dataclass
class TurnRecord:
    prompt: Prompt
    token_ids: list[int]
    logprobs: list[float]
    text: str
    parse_ok: bool
    action: AgentAction | None = None    # what was published, as the driver received it
    reward: float = 0.0
    reward_terms: tuple[float, float, float] = (0.0, 0.0, 0.0)   # (success, subgoal, behavior)


@dataclass
class EpisodeRecord:
    namespace: str
    episode_id: str
    subset: str
    index: int
    split: str
    seed: int
    success: bool = False
    truncated: bool = False         # ended at the step limit without success (not a terminal state)
    turns: list[TurnRecord] = field(default_factory=list)
    final_prompt: Prompt | None = None   # x_{T+1}, for bootstrapping a truncated episode
    wall_s: float = 0.0


@dataclass(frozen=True)
class EpisodeSpec:
    subset: str
    index: int
    split: str = "train"
    seed: int = 0



class RolloutEnv:
    """The trainer's seat in one namespace: it reads observations, task info and rewards, publishes the
    actions, and resets through the namespace's EpisodeClient (which carries the reset handshake)."""

    def __init__(self, node: Node, namespace: str, context: ContextConfig | None = None):
        self.namespace = namespace
        self.client: EpisodeClient | None = None   # set once the namespace's graph is up (environments())
        self.observations: queue.Queue = queue.Queue()
        self.rewards: queue.Queue = queue.Queue()
        self.tasks: dict[str, TaskInfo] = {}
        ns = namespace
        node.create_subscription(ObservationMsg, topics.join(ns, topics.OBSERVATION), self.observations.put,
                                 topics.READER_QOS[topics.OBSERVATION])
        node.create_subscription(RewardMsg, topics.join(ns, topics.REWARD), self.rewards.put,
                                 topics.READER_QOS[topics.REWARD])
        node.create_subscription(TaskInfoMsg, topics.join(ns, topics.TASK_INFO), self._on_task,
                                 topics.READER_QOS[topics.TASK_INFO])
        self.actions = ActionResender(node, node.create_publisher(
            topics.message_types()[topics.ACTION], topics.join(ns, topics.ACTION), topics.QOS[topics.ACTION]), RESEND_S)
        self.training_step = node.create_publisher(UInt32, topics.join(ns, topics.TRAINING_STEP), topics.LATCHED_QOS)
        self.node = node
        self.prompts = TurnPrompts(context)
        self.restart: Callable[[], None] | None = None   # set by environments(): relaunch this namespace
        self.recorder = None     # the namespace's Recording, if its rollouts are recorded: watched while playing
        self.checked = 0.0       # when check() last ran (monotonic s)
        self.spec: EpisodeSpec | None = None
        self.failures = 0        # consecutive failed episodes
        self.retries = 0         # episodes dropped and replayed, in all
        self.last_seen = "nothing yet"
        self.episode: EpisodeRecord | None = None
        self.current: Observation | None = None
        self.started = self.progress = 0.0     # episode start; last observation or action (monotonic s)

    def _on_task(self, msg: TaskInfoMsg) -> None:
        self.tasks[msg.episode_id] = convert.msg_to_task_info(msg)

    def begin(self, spec: EpisodeSpec, timeout: float) -> None:
        for q in (self.observations, self.rewards):
            while not q.empty():
                q.get_nowait()
        self.spec = spec
        self.started = self.progress = time.monotonic()
        first = convert.msg_to_observation(self.client.reset(spec.subset, spec.index, spec.split, spec.seed))
        deadline = time.monotonic() + timeout
        while first.episode_id not in self.tasks:   # latched, but it may trail the reset's answer
            if time.monotonic() > deadline:
                raise EpisodeError(f"{self.namespace}: no task_info for episode {first.episode_id}")
            time.sleep(0.002)
        self.prompts.start(self.tasks.pop(first.episode_id))
        self.episode = EpisodeRecord(self.namespace, first.episode_id, spec.subset, spec.index, spec.split, spec.seed)
        self.current = first

    def prompt(self) -> Prompt:
        obs = self.current
        return Prompt(self.prompts.system, self.prompts.user_prompt(obs), obs.image)

    def act(self, prompt: Prompt, generation: Generation) -> None:
        obs, task = self.current, self.prompts.task
        parsed = parse_response(generation.text, obs.level, task.skills)
        self.prompts.record(obs.step, parsed)
        action = to_agent_action(parsed, obs.episode_id, obs.step, generation.text)
        self.episode.turns.append(TurnRecord(prompt, generation.token_ids, generation.logprobs, generation.text,
                                             parsed.ok, action))
        self.current, self.progress = None, time.monotonic()   # the wait for the answer starts now
        self.actions.publish(convert.action_to_msg(action, self.node.get_clock().now().to_msg()))

    def wait_observation(self, timeout: float) -> bool:
        """The next observation of this episode, if it has come (False: not yet). Raises after ``timeout``
        seconds without progress."""
        expected = len(self.episode.turns)
        if time.monotonic() - self.checked > 0.2:   # polled every millisecond: look at the processes less often
            self.check()
        try:
            while True:
                obs = convert.msg_to_observation(self.observations.get_nowait())
                self.actions.observed(obs.episode_id, obs.step)
                if obs.episode_id == self.episode.episode_id and obs.step == expected:
                    self.current, self.progress = obs, time.monotonic()
                    self.last_seen = f"observation {obs.step} of {obs.episode_id}"
                    return True
        except queue.Empty:
            pass
        if time.monotonic() - self.progress > timeout:
            raise EpisodeError(f"{self.namespace}: no observation {expected} of episode {self.episode.episode_id} "
                               f"after {timeout:.0f} s (is the sim node running?)")
        return False

    def finish(self, timeout: float) -> EpisodeRecord:
        """Collect the episode's rewards (one per turn) and close it."""
        ep, last = self.episode, self.current
        ep.success = bool(last.success)
        ep.truncated = not last.success and len(ep.turns) >= self.prompts.task.max_steps
        if ep.truncated:
            ep.final_prompt = Prompt(self.prompts.system, self.prompts.user_prompt(last), last.image)
        got: dict[int, RewardMsg] = {}
        deadline = time.monotonic() + timeout
        while len(got) < len(ep.turns):
            self.check()
            try:
                msg = self.rewards.get(timeout=min(0.5, max(0.0, deadline - time.monotonic())))
            except queue.Empty:
                if time.monotonic() < deadline:
                    continue
                raise EpisodeError(f"{self.namespace}: {len(got)} of {len(ep.turns)} rewards of episode "
                                   f"{ep.episode_id} after {timeout:.0f} s (is the reward node running?)") from None
            if msg.episode_id == ep.episode_id:
                got[msg.step] = msg
        for step, turn in enumerate(ep.turns):
            r = got[step]
            turn.reward, turn.reward_terms = r.total, (r.success, r.subgoal, r.behavior)
        ep.wall_s = time.monotonic() - self.started
        self.episode, self.current, self.failures = None, None, 0
        return ep

    def check(self) -> None:
        """Raise if the namespace's graph stopped (GraphError: the episode is replayed on a relaunched graph)
        or its recorder died (RecorderError: the run stops)."""
        self.checked = time.monotonic()
        self.client.check()
        if self.recorder is not None:
            self.recorder.check()

    def publish_training_step(self, step: int) -> None:
        self.training_step.publish(UInt32(data=step))


class RolloutError(RuntimeError):
    """A namespace failed too many episodes in a row; the message names it and what it last saw."""


def _recover(env: RolloutEnv, error: Exception, max_failures: int, turn_timeout: float) -> None:
    """Drop the half-played episode (it never reaches a batch), relaunch the namespace, replay the spec."""
    env.failures += 1
    env.retries += 1
    env.episode = env.current = None
    if env.failures >= max_failures or env.restart is None:
        raise RolloutError(f"{env.namespace}: {env.failures} failed episode(s) in a row, the last: {error} "
                           f"(last seen: {env.last_seen})") from error
    print(f"[rollout] {env.namespace}: episode dropped ({error}); relaunching the namespace and retrying "
          f"{env.spec.subset}/{env.spec.index}", flush=True)
    env.restart()
    env.begin(env.spec, turn_timeout)


def collect(policy, envs: Sequence[RolloutEnv], specs: Sequence[EpisodeSpec], sampling: SamplingOptions,
            turn_timeout: float = 120.0, on_episode=None, max_failures: int = 3) -> list[EpisodeRecord]:
    """Play every episode of ``specs``, spread over the environments in lock step: each round waits for
    every running environment's observation, then generates all their turns in one batch. The batches
    are then the same from run to run (same rows, same order), so with a sampling seed a rollout repeats
    exactly, which exact resume needs. The seed seeds torch once, not once per batch. A namespace that
    stops answering loses its episode, is relaunched and replays it; ``max_failures`` in a row end the run."""
    if sampling.seed is not None:
        torch.manual_seed(sampling.seed)
        sampling = dataclasses.replace(sampling, seed=None)
    todo, done = list(specs), []

    def advance(env: RolloutEnv) -> None:
        while env.episode and env.current is None and not env.wait_observation(turn_timeout):
            time.sleep(0.001)
        if env.episode and env.current.done:
            record = env.finish(turn_timeout)
            done.append(record)
            if on_episode:
                on_episode(record)
            if todo:
                env.begin(todo.pop(0), turn_timeout)

    for env in envs:
        if todo:
            spec = todo.pop(0)
            try:
                env.begin(spec, turn_timeout)
            except (EpisodeError, GraphError) as exc:
                env.spec = spec
                _recover(env, exc, max_failures, turn_timeout)
    while any(env.episode for env in envs):
        for env in envs:
            while True:
                try:
                    advance(env)
                    break
                except (EpisodeError, GraphError) as exc:
                    _recover(env, exc, max_failures, turn_timeout)
        waiting = [env for env in envs if env.episode and env.current is not None and not env.current.done]
        if waiting:
            prompts = [env.prompt() for env in waiting]
            for env, prompt, generation in zip(waiting, prompts, policy.generate_batch(prompts, sampling)):
                env.act(prompt, generation)
    return done


def wait_until_gone(node: Node, namespace: str, timeout: float = 30.0) -> float:
    """Wait until no driver publishes this namespace's observations; returns the seconds waited. A killed
    node's endpoints stay in this process's discovery cache until its lease runs out (FastDDS: 20 s); a
    graph relaunched before then finds the dead reset server "ready", and the first reset request goes
    to it and is lost."""
    start = time.monotonic()
    while node.count_publishers(topics.join(namespace, topics.OBSERVATION)) and time.monotonic() < start + timeout:
        time.sleep(0.1)
    return time.monotonic() - start


@contextlib.contextmanager
def environments(nodes: list[dict], namespaces: Sequence[str], context: ContextConfig | None = None,
                 workdir=None, env: dict | None = None, node_name: str = "ppo_trainer"):
    """Start ``nodes`` (a sim and a reward node, say) in each namespace, each namespace through its own
    `era launch`, with the trainer's seats already on the topics, so each graph's readiness check sees the
    trainer as its actor. Yields the RolloutEnvs; stops every graph on exit."""
    own_rclpy = init_rclpy()
    node = rclpy.create_node(node_name)
    spinner = SpinThread(node, name=node_name)
    envs = [RolloutEnv(node, ns, context) for ns in namespaces]
    graphs: dict[str, contextlib.ExitStack] = {}

    def launch(rollout_env: RolloutEnv) -> None:
        stack = contextlib.ExitStack()
        rollout_env.client = stack.enter_context(running_graph(nodes, rollout_env.namespace, workdir=workdir, env=env))
        graphs[rollout_env.namespace] = stack

    def relaunch(rollout_env: RolloutEnv) -> None:
        try:
            graphs.pop(rollout_env.namespace).close()
        except GraphError as exc:   # expected: the node that stopped answering is why we are here
            print(f"[rollout] {rollout_env.namespace}: the old graph ended badly: {str(exc).splitlines()[0]}",
                  flush=True)
        waited = wait_until_gone(node, rollout_env.namespace)
        print(f"[rollout] {rollout_env.namespace}: the old driver left the graph after {waited:.1f} s; relaunching",
              flush=True)
        launch(rollout_env)

    try:
        for rollout_env in envs:
            rollout_env.restart = lambda e=rollout_env: relaunch(e)
            launch(rollout_env)
        yield envs
    finally:
        errors = []
        for stack in graphs.values():
            try:
                stack.close()
            except GraphError as exc:
                errors.append(exc)
        spinner.close()
        if own_rclpy:
            rclpy.try_shutdown()
    if errors:   # reached only when the body ended normally; otherwise its own exception goes on
        raise errors[0]
