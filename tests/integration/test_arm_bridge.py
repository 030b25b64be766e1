"""The robot side, with real processes: `era check-driver` passes on the simulator, on the arm bridge and
on the skill bridge (each against the fake arm), and fails, saying what is wrong, on drivers broken on
purpose; the arm bridge refuses a goal outside its box before the arm hears of it; the unchanged agent and
reward nodes run recorded episodes against bridge + fake arm."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
import rclpy
from era_msgs.msg import AgentAction, Observation
from era_msgs.srv import Reset
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Bool

from era_ros.contract import topics
from era_ros.bags.recording import wait_for_recorder
from tests.integration.graph import running_graph

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]


@contextmanager
def processes(*commands):
    procs = [subprocess.Popen(c, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO)
             for c in commands]
    try:
        yield procs
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def node(executable, ns, *params):
    return [str(BIN / executable), "--ros-args", "-r", f"__ns:={ns}", *[a for p in params for a in ("-p", p)]]


def check_driver(ns, *extra):
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "check-driver", "--namespace", ns, "--timeout", "60",
                          "--json", *extra], capture_output=True, text=True, timeout=300)
    return out.returncode, json.loads(out.stdout.strip().splitlines()[-1]), out.stdout


DRIVERS = {
    "sim": lambda ns: [node("era-sim-node", ns, "image_size:=64")],
    "arm_bridge": lambda ns: [node("era-fake-arm", ns), node("era-arm-bridge", ns, "task.image_size:=64")],
    "skill_bridge": lambda ns: [node("era-fake-arm", ns), node("era-skill-bridge", ns, "task.image_size:=64",
                                                               "task.skills:=find a Apple;pick up the Apple")],
}


@pytest.mark.parametrize("driver", [pytest.param("sim", marks=pytest.mark.slow), "arm_bridge",
                                    pytest.param("skill_bridge", marks=pytest.mark.slow)])
def test_check_driver_passes_on_the_project_drivers(driver):
    ns = f"/ck_{driver}"
    task = [] if driver == "sim" else ["--task-id", "put the red cube on the blue cube"]
    with processes(*DRIVERS[driver](ns)):
        code, result, out = check_driver(ns, *task)
    assert code == 0 and result["passed"], out
    assert {c["name"] for c in result["checks"]} >= {"task_info latched", "duplicate action ignored",
                                                      "done at the step limit", "qos task_info"}


@pytest.mark.parametrize("fault, failing, says", [
    ("step_skip", "step handshake", "observation 2"),
    ("volatile_task_info", "task_info latched", "not transient local"),
    ("no_dedup", "duplicate action ignored", "executed twice"),
])
def test_check_driver_fails_on_a_broken_driver_and_says_why(fault, failing, says):
    ns = f"/ck_{fault}"
    with processes([sys.executable, "-m", "tests.integration.broken_driver", fault, "--ros-args", "-r", f"__ns:={ns}"]):
        code, result, out = check_driver(ns)
    failed = {c["name"]: c["detail"] for c in result["checks"] if not c["ok"]}
    assert code == 1 and not result["passed"] and failing in failed and says in failed[failing], out


@pytest.mark.slow
def test_the_baseline_of_the_broken_drivers_passes():
    """The faults above are the only thing wrong with them."""
    with processes([sys.executable, "-m", "tests.integration.broken_driver", "none", "--ros-args", "-r", "__ns:=/ck_ok"]):
        code, result, out = check_driver("/ck_ok")
    assert code == 0, out


def test_a_goal_outside_the_workspace_is_refused_before_the_arm_hears_of_it_and_an_operator_ends_the_task():
    ns = "/bounds"
    with processes(node("era-fake-arm", ns), node("era-arm-bridge", ns, "task.image_size:=32",
                                                  "workspace.bounds_max:=[0.7, 0.5, 0.9]")):
        rclpy.init()
        probe = rclpy.create_node("bounds_probe", namespace=ns)
        goals, observations = [], []
        probe.create_subscription(PoseStamped, "robot/goal_pose", goals.append, 10)
        probe.create_subscription(Observation, topics.OBSERVATION, observations.append,
                                  topics.READER_QOS[topics.OBSERVATION])
        actions = probe.create_publisher(AgentAction, topics.ACTION, topics.QOS[topics.ACTION])
        success = probe.create_publisher(Bool, "robot/task_success", 10)
        reset = probe.create_client(Reset, topics.RESET)
        executor = SingleThreadedExecutor()
        executor.add_node(probe)

        def spin_until(cond, seconds=60):
            end = time.monotonic() + seconds
            while not cond() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            return cond()

        try:
            assert reset.wait_for_service(timeout_sec=60)
            assert spin_until(lambda: probe.count_publishers(f"{ns}/robot/goal_pose") > 0)   # the bridge's goal writer
            future = reset.call_async(Reset.Request(task_id="touch the red cube", observation_subscribers=1))
            assert spin_until(future.done) and future.result().ok
            episode = future.result().observation.episode_id

            def act(step, z):
                actions.publish(AgentAction(episode_id=episode, step=step, kind="vector", parse_ok=True,
                                            vector=[50.0, 50.0, float(z), 60.0, 60.0, 60.0, 1.0]))
                assert spin_until(lambda: any(o.step == step + 1 for o in observations))
                return next(o for o in observations if o.step == step + 1)

            high = act(0, 80)                     # z = 1.405 m, above the 0.9 m box
            executor.spin_once(timeout_sec=1.0)
            assert not high.last_action_valid and "outside the arm's workspace" in high.feedback and not goals
            low = act(1, 20)                      # z = 0.805 m: inside, so the arm is sent there
            assert low.last_action_valid and not low.done and spin_until(lambda: len(goals) == 1)
            assert abs(goals[0].pose.position.z - 0.805) < 1e-9
            success.publish(Bool(data=True))      # an operator says the task is done
            executor.spin_once(timeout_sec=1.0)
            last = act(2, 20)
            assert last.success and last.done
        finally:
            probe.destroy_node()
            rclpy.shutdown()


def test_agent_and_reward_nodes_run_recorded_episodes_against_bridge_and_fake_arm(tmp_path):
    ns = "/robot_graph"
    tasks = tmp_path / "tasks.yaml"
    tasks.write_text("".join(f"- instruction: put the {c} cube on the green cube\n  task_type: stack\n  max_steps: 3\n"
                             for c in ("red", "blue", "red")))
    bag = tmp_path / "bag"
    rec = subprocess.Popen([sys.executable, "-m", "era_ros.cli", "record", "-o", str(bag), "--namespace", ns],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    nodes = [{"name": "fake_arm", "executable": "era-fake-arm"},
             {"name": "arm_bridge", "executable": "era-arm-bridge",
              "parameters": {"task.tasks_file": str(tasks), "task.image_size": 64}},
             {"name": "agent_node", "executable": "era-agent-node",
              "parameters": {"tiny_size": "xs", "sampling.max_new_tokens": 16}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    with running_graph(tmp_path, nodes, namespace=ns) as client:
        wait_for_recorder(client)
        results = client.run_episodes(["robot"], 3)["robot"]
        time.sleep(1.0)
    rec.send_signal(signal.SIGINT)
    rec_out, _ = rec.communicate(timeout=60)
    assert [r.steps for r in results] == [3, 3, 3] and all(len(r.rewards) == 3 for r in results), rec_out
    assert len({r.episode_id for r in results}) == 3
    stats = subprocess.run([sys.executable, "-m", "era_ros.cli", "dataset", "stats", str(bag), "--json"],
                           capture_output=True, text=True, timeout=120)
    result = json.loads(stats.stdout.strip().splitlines()[-1])
    assert result["episodes"] == 3 and not result["errors"], stats.stdout + stats.stderr
    # No trajectory sample: the untrained agent's turns were refused and no one reported success
    # (a demonstration on the robot needs executed actions and the success topic; docs/driver.md).
    assert stats.returncode == 1 and result["rows"] == [], stats.stdout
