"""`era check-driver`: does a running driver meet the contract of docs/interfaces.md?

It exercises the driver only through the contract (the reset service and the topics, era_msgs types, the
QoS of era_ros.contract.topics), never through its code, so it checks anyone's driver: the simulator, a
robot bridge, a driver written in C++. Every check is one line of the report; the exit code is 0 only
when all pass. The actions it sends are refused ones (unparsable, wrong kind, out of range), which a
driver must count as steps without moving anything, plus one executable action for the step handshake:
`--action` chooses it (a real robot moves there), `--no-motion` leaves it out.
"""
from __future__ import annotations

import json
import queue
import time
from dataclasses import dataclass

from era_ros.report import add_report_command, report
from era_ros.contract import topics

QUIET_S = 1.0   # how long "nothing happens" is watched for (stale / duplicate actions, after done)


class CheckFailed(Exception):
    """A check that cannot continue: the report names it and the checks that depend on it are skipped."""


@dataclass
class Check:
    name: str
    ok: bool
    detail: str


class DriverProbe:
    """The client side of the contract, with everything it received kept in order."""

    def __init__(self, namespace: str, timeout: float):
        import rclpy
        from era_msgs.msg import AgentAction, Observation, SimState, TaskInfo
        from era_msgs.srv import Reset
        from rclpy.executors import SingleThreadedExecutor

        self.ns, self.timeout = namespace.rstrip("/"), timeout
        self.AgentAction, self.TaskInfo, self.Reset = AgentAction, TaskInfo, Reset
        self.node = rclpy.create_node("check_driver", namespace=self.ns or "/")
        self.observations: queue.Queue = queue.Queue()
        self.sim_states: list = []
        self.node.create_subscription(Observation, topics.OBSERVATION, self.observations.put,
                                      topics.READER_QOS[topics.OBSERVATION])
        self.node.create_subscription(SimState, topics.SIM_STATE, self.sim_states.append,
                                      topics.READER_QOS[topics.SIM_STATE])
        self.actions = self.node.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        self.reset_client = self.node.create_client(Reset, topics.RESET)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def name(self, topic: str) -> str:
        return topics.join(self.ns, topic)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def wait_until(self, condition, seconds: float) -> bool:
        end = time.monotonic() + seconds
        while not condition():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def reset(self, request):
        if not self.reset_client.wait_for_service(timeout_sec=self.timeout):
            raise CheckFailed(f"no `reset` service at {self.name(topics.RESET)} within {self.timeout:g} s")
        if not self.wait_until(lambda: self.actions.get_subscription_count() > 0, self.timeout):
            raise CheckFailed(f"the driver does not subscribe to {self.name(topics.ACTION)}")
        future = self.reset_client.call_async(request)
        if not self.wait_until(future.done, self.timeout):
            raise CheckFailed(f"reset did not answer within {self.timeout:g} s")
        return future.result()

    def next_observation(self, seconds: float):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                return self.observations.get_nowait()
            except queue.Empty:
                self.executor.spin_once(timeout_sec=0.05)
        return None

    def quiet(self, seconds: float = QUIET_S) -> list:
        """Everything that arrives on `observation` within `seconds` (a driver that ignores must send none)."""
        self.spin(seconds)
        got = []
        while not self.observations.empty():
            got.append(self.observations.get_nowait())
        return got

    def send(self, episode_id: str, step: int, **fields) -> None:
        msg = self.AgentAction(episode_id=episode_id, step=step, raw_text=fields.pop("raw_text", "(check-driver)"),
                               **fields)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.actions.publish(msg)

    def late_task_info(self, episode_id: str):
        """A reader created after the reset: a latched task_info still reaches it."""
        got = []
        sub = self.node.create_subscription(self.TaskInfo, topics.TASK_INFO, got.append,
                                            topics.READER_QOS[topics.TASK_INFO])
        self.wait_until(lambda: any(m.episode_id == episode_id for m in got), 5.0)
        self.node.destroy_subscription(sub)
        return next((m for m in got if m.episode_id == episode_id), None)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def unparsable() -> dict:
    return {"kind": "none", "parse_ok": False, "parse_error": "check-driver: deliberately unparsable", "skill_id": -1}


def wrong_kind(level: str) -> dict:
    if level == "low":
        return {"kind": "skill", "parse_ok": True, "skill_id": 0, "skill_name": "find a Apple"}
    return {"kind": "vector", "parse_ok": True, "skill_id": -1, "vector": [50.0, 50.0, 50.0, 60.0, 60.0, 60.0, 1.0]}


def out_of_range(level: str, skills: list) -> dict:
    if level == "low":
        return {"kind": "vector", "parse_ok": True, "skill_id": -1, "vector": [150.0, 50.0, 50.0, 60.0, 60.0, 60.0, 1.0]}
    return {"kind": "skill", "parse_ok": True, "skill_id": len(skills) + 5, "skill_name": "find a Unicorn"}


def executable(level: str, skills: list, text: str) -> dict:
    """The one action that may move the robot: `--action` ('[X, Y, Z, R, P, Y, G]' or "[id, 'name']")."""
    if text:
        value = json.loads(text.replace("'", '"'))
        if level == "low":
            return {"kind": "vector", "parse_ok": True, "skill_id": -1, "vector": [float(v) for v in value]}
        return {"kind": "skill", "parse_ok": True, "skill_id": int(value[0]), "skill_name": str(value[1])}
    if level == "low":
        return {"kind": "vector", "parse_ok": True, "skill_id": -1, "vector": [50.0, 50.0, 50.0, 60.0, 60.0, 60.0, 1.0]}
    return {"kind": "skill", "parse_ok": True, "skill_id": skills[0].id, "skill_name": skills[0].name}


def qos_checks(probe: DriverProbe) -> list[Check]:
    """The driver's endpoints on each contract topic and their QoS (a volatile writer does not match a
    transient-local reader, so the latched topics must be transient local on the driver's side too)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    want = {topics.OBSERVATION: (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE),
            topics.TASK_INFO: (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL),
            topics.SIM_STATE: (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)}
    out = []
    for topic, (reliability, durability) in want.items():
        infos = [i for i in probe.node.get_publishers_info_by_topic(probe.name(topic)) if i.node_name != "check_driver"]
        if not infos:
            out.append(Check(f"qos {topic}", False, f"nothing publishes {probe.name(topic)}"))
            continue
        q = infos[0].qos_profile
        ok = q.reliability == reliability and q.durability == durability
        out.append(Check(f"qos {topic}", ok, f"{q.reliability.name.lower()}, {q.durability.name.lower()}"
                         + ("" if ok else f" (the contract: {reliability.name.lower()}, {durability.name.lower()})")))
    readers = [i for i in probe.node.get_subscriptions_info_by_topic(probe.name(topics.ACTION))
               if i.node_name != "check_driver"]
    ok = bool(readers) and readers[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
    out.append(Check(f"qos {topics.ACTION} (reader)", ok,
                     readers[0].qos_profile.reliability.name.lower() if readers else "the driver does not read actions"))
    return out


def run_checks(probe: DriverProbe, request, action_text: str = "", motion: bool = True) -> list[Check]:
    checks: list[Check] = []

    def check(name: str, ok: bool, detail: str) -> bool:
        checks.append(Check(name, bool(ok), detail))
        return bool(ok)

    def expect_step(name: str, episode: str, step: int, refused: bool):
        obs = probe.next_observation(probe.timeout)
        if obs is None:
            raise CheckFailed(f"{name}: no observation for step {step} within {probe.timeout:g} s")
        good = obs.episode_id == episode and obs.step == step and (not refused or not obs.last_action_valid)
        detail = f"step {obs.step}, last_action_valid {obs.last_action_valid}, feedback {obs.feedback[:70]!r}"
        if refused:
            good = good and bool(obs.feedback)
        check(name, good, detail if good else f"expected step {step}{' refused with feedback' if refused else ''}; "
              f"got {obs.episode_id}/{detail}")
        return obs

    try:
        response = probe.reset(request)
        if not check("reset", response.ok, response.message):
            return checks
        first = response.observation
        episode, level = first.episode_id, first.level
        check("reset observation", first.step == 0 and bool(episode) and level in ("low", "high"),
              f"episode {episode!r}, step {first.step}, level {level!r}")
        obs = probe.next_observation(probe.timeout)
        check("step-0 observation published", obs is not None and obs.episode_id == episode and obs.step == 0,
              "on the topic as well" if obs is not None else "the handshake named this reader; nothing came")
        if obs is not None:
            img = obs.image
            check("image", img.encoding == "rgb8" and img.width > 0 and img.height > 0 and img.step == img.width * 3
                  and len(img.data) == img.width * img.height * 3,
                  f"{img.encoding} {img.width}x{img.height}, step {img.step}, {len(img.data)} bytes")
        info = probe.late_task_info(episode)
        if not check("task_info latched", info is not None, "a reader created after the reset received it"
                     if info is not None else "a reader created after the reset received nothing (not transient local?)"):
            raise CheckFailed("no task_info: the step limit is unknown")
        skills = list(info.skills)
        check("task_info fields", info.level == level and info.max_steps > 0 and info.instruction == first.instruction
              and (level == "low" or bool(skills)),
              f"level {info.level!r}, max_steps {info.max_steps}, {len(skills)} skills, instruction {info.instruction[:50]!r}")
        checks.extend(qos_checks(probe))

        step = 0
        if motion:
            probe.send(episode, step, **executable(level, skills, action_text))
            obs = probe.next_observation(probe.timeout)
            check("step handshake", obs is not None and obs.episode_id == episode and obs.step == 1,
                  f"action for step 0 -> observation {obs.step}: {obs.feedback[:70]!r}" if obs is not None
                  else f"no observation within {probe.timeout:g} s")
            if obs is None:
                raise CheckFailed("the driver does not answer actions")
            if obs.step != 1:
                raise CheckFailed(f"the driver numbers steps its own way (step {obs.step} after step 0): "
                                  "the checks that count steps cannot run")
            step = obs.step
        probe.send(episode, step + 5, **unparsable())
        probe.send("not-this-episode", step, **unparsable())
        extra = probe.quiet()
        check("stale actions ignored", not extra, "an action for a future step and one for another episode: no turn"
              if not extra else f"the driver answered with step(s) {[o.step for o in extra]}")
        step += len(extra)
        probe.send(episode, step, **unparsable())
        probe.send(episode, step, **unparsable())
        expect_step("unparsable action refused", episode, step + 1, refused=True)
        extra = probe.quiet()
        check("duplicate action ignored", not extra, "the same action twice: one turn" if not extra else
              f"executed twice: observation(s) {[o.step for o in extra]} followed")
        step += 1 + len(extra)
        probe.send(episode, step, **wrong_kind(level))
        expect_step("wrong-kind action refused", episode, step + 1, refused=True)
        step += 1
        probe.send(episode, step, **out_of_range(level, skills))
        expect_step("out-of-range action refused", episode, step + 1, refused=True)
        step += 1
        last = None
        while step < info.max_steps:
            probe.send(episode, step, **unparsable())
            last = probe.next_observation(probe.timeout)
            if last is None or last.step != step + 1:
                raise CheckFailed(f"step limit: no observation {step + 1} (got "
                                  f"{'none' if last is None else last.step})")
            step += 1
        check("done at the step limit", last is not None and last.done and last.step == info.max_steps,
              f"observation {step} of {info.max_steps}: done {last.done if last else '?'}")
        probe.send(episode, step, **unparsable())
        extra = probe.quiet()
        check("actions after done ignored", not extra, "no turn" if not extra else f"observation(s) {[o.step for o in extra]}")
        states = {(s.episode_id, s.step) for s in probe.sim_states}
        missing = [s for s in range(step + 1) if (episode, s) not in states]
        check("sim_state every turn", not missing, f"{step + 1} turns" if not missing else f"none for steps {missing}")
    except CheckFailed as exc:
        check("aborted", False, str(exc))
    return checks


def check_driver(args) -> int:
    import rclpy

    rclpy.init()
    probe = DriverProbe(args.namespace, args.timeout)
    try:
        request = probe.Reset.Request(task_id=args.task_id, split=args.split, observation_subscribers=1)
        checks = run_checks(probe, request, args.action, motion=not args.no_motion)
    finally:
        probe.close()
        rclpy.try_shutdown()
    passed = all(c.ok for c in checks)
    report(f"era check-driver {args.namespace or '/'}: {'PASS' if passed else 'FAIL'} "
           f"({sum(c.ok for c in checks)}/{len(checks)} checks)",
           ["check", "result", "detail"], [[c.name, "pass" if c.ok else "FAIL", c.detail] for c in checks],
           {"namespace": args.namespace, "passed": passed, "checks": [vars(c) for c in checks]}, args.json)
    return 0 if passed else 1


def register(subparsers) -> None:
    p = add_report_command(subparsers, "check-driver", check_driver, "check a running driver against the contract",
                           __doc__, "namespace, passed, checks[{name, ok, detail}].")
    p.add_argument("--namespace", default="", help="the driver's namespace, e.g. /robot")
    p.add_argument("--task-id", default="base/0", help="reset request task_id: 'subset/index' or a free-form task")
    p.add_argument("--split", default="eval", help="reset request split")
    p.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the service, a reset, a turn")
    p.add_argument("--action", default="", help="the executable action of the handshake (default: the grid "
                   "centre, open gripper / skill 0)")
    p.add_argument("--no-motion", action="store_true", help="send only actions a driver must refuse")
