r"""Prompts must be the paper's text to the character: the trained model has seen nothing else.

The expected system prompts below are the appendix "Agent Prompt" boxes converted from the LaTeX with
fixed rules (\#\# -> ##, \newline -> line break, blank source line -> paragraph break, \texttt{x} -> x),
not output of the code under test. The user prompts are the paper's dataset examples.
"""
import json

import pytest

from era_ros.contract.action_space import Skill
from era_ros.contract.messages import HIGH, LOW, ObjectState
from era_ros.agent_framework.prompts import additional_info, history_entry, system_prompt, user_prompt

PAPER_HIGH_LEVEL = """## You are a robot operating in a home. Given a task, you must accomplish the task using a defined set of actions to achieve the desired outcome.
## Action Descriptions and Validity Rules
• Find: Parameterized by the name of the receptacle to navigate to. So long as the object is present in the scene, this skill is always valid.
• Pick up: Parameterized by the name of the object to pick. Only valid if the robot is close to the object, not holding another object, and the object is not inside a closed receptacle.
• Put down: Parameterized by the name of the object to put down to a nearby receptacle. Only valid if the robot is holding an object.
• Drop: Parameterized by the name of the object to put down. It is different from the Put down action, as this does not guarantee the held object will be put into a specified receptacle.
• Open: Parameterized by the name of the receptacle to open. Only valid if the receptacle is closed and the robot is close to the receptacle.
• Close: Parameterized by the name of the receptacle to close. Only valid if the receptacle is open and the robot is close to the receptacle.
• Turn on: Parameterized by the name of the object to turn on. Only valid if the object is turned off and the robot is close to the object.
• Turn off: Parameterized by the name of the object to turn off. Only valid if the object is turned on and the robot is close to the object.
• Slice: Parameterized by the name of the object to slice. Only valid if the object is sliceable and the robot is close to the object.
## The available action id (0 - {last_id}) and action names are: {skill_set}.

## Guidelines
1. **Output Plan**: Avoid generating empty plan. Each plan should include no more than 20 actions.
2. **Visibility**: Always locate a visible object by the 'find' action before interacting with it.
3. **Action Guidelines**: Make sure match the action name and its corresponding action id in the output.
Avoid performing actions that do not meet the defined validity criteria. For instance, if you want to put object in a receptacle, use 'put down' rather than 'drop' actions.
4. **Prevent Repeating Action Sequences**: Do not repeatedly execute the same action or sequence of actions.
Try to modify the action sequence because previous actions do not lead to success.
5. **Multiple Instances**: There may be multiple instances of the same object, distinguished by an index following their names, e.g., Cabinet_2, Cabinet_3. You can explore these instances if you do not find the desired object in the current receptacle.
6. **Reflection on History and Feedback**: Use interaction history and feedback from the environment to refine and improve your current plan.
If the last action is invalid, reflect on the reason, such as not adhering to action rules or missing preliminary actions, and adjust your plan accordingly.

**Generation Guide**
- Include the thinking process between <|think_start|> and <|think_end|>.
- Include only the target action in <|action_start|> and <|action_end|>, i.e., the content inside should be nothing more than [action_id, 'action_name'], where the action id is an integer and the action name is the corresponding name. Do not include any other text, such as quotation marks."""

PAPER_LOW_LEVEL = """## You are a Franka Panda robot with a parallel gripper. You can perform various tasks and output a sequence of gripper actions to accomplish a given task with images of your status. The input space, output action space and color space are defined as follows:

** Input Space **
- Each input object is represented as a 3D discrete position in the following format: [X, Y, Z].
- There is a red XYZ coordinate frame located in the top-left corner of the table. The X-Y plane is the table surface.
- The allowed range of X, Y, Z is [0, 100].
- Objects are ordered by Y in ascending order.

** Output Action Space **
- Each output action is represented as a 7D discrete gripper action in the following format: [X, Y, Z, Roll, Pitch, Yaw, Gripper state].
- X, Y, Z are the 3D discrete position of the gripper in the environment. It follows the same coordinate system as the input object coordinates.
- The allowed range of X, Y, Z is [0, 100].
- Roll, Pitch, Yaw are the 3D discrete orientation of the gripper in the environment, represented as discrete Euler Angles.
- The allowed range of Roll, Pitch, Yaw is [0, 120] and each unit represents 3 degrees.
- Gripper state is 0 for close and 1 for open.

** Color space **
- Each object can be described using one of the colors below:
["red", "maroon", "lime", "green", "blue", "navy", "yellow", "cyan", "magenta", "silver", "gray", "olive", "purple", "teal", "azure", "violet", "rose", "black", "white"],

** Generation Guide **
- Include the thinking process between <|think_start|> and <|think_end|>
- Include only the target action in <|action_start|> and <|action_end|>, i.e. the content inside <|action_start|> and <|action_end|> should be nothing more than the 7-DoF vector. Do not include any other thing, such as ''."""

SKILLS = [Skill(0, "find a Cart"), Skill(1, "pick up the Plate"), Skill(2, "put down the object in hand")]


def test_high_level_system_prompt_is_the_papers():
    expected = PAPER_HIGH_LEVEL.format(
        last_id=2, skill_set="[[0, 'find a Cart'], [1, 'pick up the Plate'], [2, 'put down the object in hand']]")
    assert system_prompt(HIGH, SKILLS) == expected


def test_low_level_system_prompt_is_the_papers_and_ignores_skills():
    assert system_prompt(LOW) == PAPER_LOW_LEVEL
    assert system_prompt(LOW, SKILLS) == PAPER_LOW_LEVEL


def test_system_prompt_refuses_what_it_cannot_build():
    with pytest.raises(ValueError):
        system_prompt(HIGH, [])
    with pytest.raises(ValueError):
        system_prompt("mid", SKILLS)


def test_first_high_level_user_prompt_matches_the_raw_trajectory_example():
    assert user_prompt("Set plate with a spoon in it on the kitchen table", [], None) == (
        "instruction: Set plate with a spoon in it on the kitchen table\n"
        "interaction_history: []\n"
        "Based on the above information, please provide the action for the next step to complete the task. "
        "Think, then act.")


def test_low_level_user_prompt_matches_the_manipulation_example():
    # EB-Manipulation raw trajectory, step 2 (the paper prints a stray second "]" after the list).
    thinking = ("Based on the interaction history and current observation, I am in the middle of the last plan "
                "and will continue carrying it out.")
    history = [history_entry(2, thinking, "[35, 15, 17, 0, 60, 0, 0]", "Last action was successful.")]
    info = '{"object 1": [35, 15, 17], "object 2": [57, 18, 18], "object 3": [49, 37, 17], ' \
           '"object 4": [76, 69, 17], "object 5": [54, 81, 18]}'
    assert user_prompt("Pick up the star and place it into the red container.", history, info) == (
        "instruction: Pick up the star and place it into the red container.\n"
        'interaction_history: [{"step_id": 2, "thinking": "Based on the interaction history and current '
        'observation, I am in the middle of the last plan and will continue carrying it out.", '
        '"action": "[35, 15, 17, 0, 60, 0, 0]", "env_feedback": "Last action was successful."}]\n'
        'additional_info: {"object 1": [35, 15, 17], "object 2": [57, 18, 18], "object 3": [49, 37, 17], '
        '"object 4": [76, 69, 17], "object 5": [54, 81, 18]}\n'
        "Based on the above information, please provide the action for the next step to complete the task. "
        "Think, then act.")


def test_history_newlines_are_escaped_like_the_paper():
    # The paper's plans show "\n" literally inside the JSON history: real newlines, JSON-escaped.
    history = [history_entry(1, "1. Move above the star\n2. Lower the gripper", "[1]", "ok")]
    line = user_prompt("x", history).splitlines()[1]
    assert '"thinking": "1. Move above the star\\n2. Lower the gripper"' in line
    assert json.loads(line.removeprefix("interaction_history: ")) == history


def test_additional_info_orders_objects_by_y_and_numbers_from_one():
    def obj(name, grid):   # world position of the grid cell (0.01 m bins from (-0.3, -0.5, 0.6))
        return ObjectState(name, name, "red", position=tuple(lo + 0.01 * g for lo, g in zip((-0.3, -0.5, 0.6), grid)),
                           grid=grid)
    objects = [obj("container_red", (76, 69, 17)), obj("star", (35, 15, 17)), obj("cylinder", (54, 81, 18)),
               obj("container_purple", (49, 37, 17)), obj("cube", (57, 18, 18))]
    assert additional_info(objects) == ('{"object 1": [35, 15, 17], "object 2": [57, 18, 18], '
                                        '"object 3": [49, 37, 17], "object 4": [76, 69, 17], '
                                        '"object 5": [54, 81, 18]}')


def test_history_entry_keys_are_in_the_papers_order():
    assert list(history_entry(0, "t", "a", "f")) == ["step_id", "thinking", "action", "env_feedback"]


def test_the_named_skill_list_repeats_each_id_after_its_name_and_the_paper_list_stays_the_default():
    from era_ros.agent_framework.prompts import format_skill_set

    skills = [Skill(0, "find a Apple"), Skill(1, "pick up the Apple")]
    assert format_skill_set(skills) == "[[0, 'find a Apple'], [1, 'pick up the Apple']]"
    assert format_skill_set(skills, "named") == "[[0, 'find a Apple'] (id 0), [1, 'pick up the Apple'] (id 1)]"
    assert "[1, 'pick up the Apple'] (id 1)" in system_prompt(HIGH, skills, "named")
    assert system_prompt(HIGH, skills) == system_prompt(HIGH, skills, "paper")
    with pytest.raises(ValueError, match="named"):
        format_skill_set(skills, "numbered")
