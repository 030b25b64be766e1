"""The bridges' episode logic against a scripted robot port: tasks from a file or free text, refusals
before the arm moves, the arm's verdicts as feedback, success only when someone reports it."""
from __future__ import annotations

import numpy as np
import pytest

from arm_bridge.driver import ArmBridge, BridgeConfig, Sensors, SkillBridge, load_tasks
from arm_bridge.workspace import Workspace
from era_ros.contract.action_space import Skill
from era_ros.contract.messages import KIND_SKILL, KIND_VECTOR, AgentAction, ObjectState


class ScriptedRobot:
    """The robot side of a port: answers with the verdicts it is given and keeps what it was sent."""

    def __init__(self, verdicts=()):
        self.verdicts, self.sent = list(verdicts), []
        self.state = Sensors(frames=1, image=np.zeros((30, 40, 3), np.uint8),
                             objects=[ObjectState("b", "cube", position=(0.1, 0.2, 0.7)),
                                      ObjectState("a", "cube", position=(0.1, -0.2, 0.7))])

    def sensors(self):
        return self.state

    def wait_frame(self, after, timeout):
        self.state.frames += 1
        return True

    def move(self, goal, timeout):
        self.sent.append(("move", goal))
        return self.verdicts.pop(0) if self.verdicts else None

    def grip(self, open_):
        self.sent.append(("grip", open_))

    def skill(self, skill, timeout):
        self.sent.append(("skill", skill))
        return self.verdicts.pop(0) if self.verdicts else None

    def clear_success(self):
        self.state.success = False


def vector(*v):
    return AgentAction("e", 0, "", kind=KIND_VECTOR, vector=tuple(float(x) for x in v))


def test_free_text_task_then_refusals_and_verdicts_as_feedback():
    robot = ScriptedRobot(verdicts=[None, "joint limit"])
    bridge = ArmBridge(BridgeConfig(image_size=16, max_steps=4), robot,
                       Workspace(origin=(0.0, 0.0, -0.5), bounds_min=(-0.3, -0.5, 0.1), bounds_max=(0.7, 0.5, 0.5)))
    info, obs = bridge.reset("", 0, instruction="stack a on b")
    assert info.instruction == "stack a on b" and info.index == -1 and info.max_steps == 4
    assert obs.image.shape == (16, 16, 3) and [o.name for o in obs.objects] == ["a", "b"]   # by Y
    assert obs.objects[0].position == pytest.approx((0.1, -0.2, 1.2)) and obs.objects[0].grid == (40, 30, 60)
    refused = bridge.step(vector(50, 50, 99, 60, 60, 60, 1))         # z = 1.595 - 0.5 > 0.5
    assert not refused.last_action_valid and "outside the arm's workspace" in refused.feedback and not robot.sent
    moved = bridge.step(vector(50, 50, 20, 60, 60, 60, 0))
    assert moved.last_action_valid and moved.feedback == "Last action was successful."
    assert [kind for kind, _ in robot.sent] == ["move", "grip"] and robot.sent[1] == ("grip", False)
    failed = bridge.step(vector(50, 50, 20, 60, 60, 60, 1))
    assert failed.feedback == "Last action is invalid. the arm did not reach the goal: joint limit"
    robot.state.success = True                                         # an operator's verdict
    done = bridge.step(vector(50, 50, 20, 60, 60, 60, 1))
    assert done.step == 4 and done.done and done.success and bridge.sim_state().success
    bridge.reset("", 0, instruction="again")
    assert not robot.state.success                                     # a new episode starts unsolved


def test_tasks_by_index_and_the_skill_bridge(tmp_path):
    tasks = tmp_path / "tasks.yaml"
    tasks.write_text("- instruction: fetch the apple\n  skills: [find a Apple, pick up the Apple]\n  max_steps: 2\n")
    robot = ScriptedRobot(verdicts=["gripper empty"])
    bridge = SkillBridge(BridgeConfig(tasks_file=str(tasks)), robot)
    info, _ = bridge.reset("robot", 0)
    assert info.skills == [Skill(0, "find a Apple"), Skill(1, "pick up the Apple")] and info.max_steps == 2
    obs = bridge.step(AgentAction("e", 0, "", kind=KIND_SKILL, skill_id=1, skill_name="pick up the Apple"))
    assert robot.sent == [("skill", Skill(1, "pick up the Apple"))] and "the skill failed: gripper empty" in obs.feedback
    with pytest.raises(IndexError, match="task 3 is not in"):
        bridge.reset("robot", 3)
    with pytest.raises(ValueError, match="no tasks_file"):
        SkillBridge(BridgeConfig(), robot).reset("robot", 0)


@pytest.mark.parametrize("text, says", [("- {instruction: a, colour: red}\n", "task 0"),
                                        ("- {task_type: x}\n", "needs an `instruction`"),
                                        ("instruction: a\n", "a YAML list")])
def test_a_bad_tasks_file_names_the_file_and_the_task(tmp_path, text, says):
    path = tmp_path / "tasks.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=says) as err:
        load_tasks(str(path))
    assert str(path) in str(err.value)


def test_the_simulator_refuses_a_free_text_task():
    from sim_node.suites import make_simulator

    with pytest.raises(ValueError, match="free-form instructions are for robot drivers"):
        make_simulator("low", 32, 0).reset("", -1, instruction="do something")
