"""The agent's prompts, verbatim from the paper's appendix "Agent Prompt" and its dataset examples.

The trained model has only ever seen these exact strings, so every character is part of the interface:
the system prompts are the two "Training System Prompt" boxes with LaTeX turned into plain text, and the
user prompt is the layout of the raw-trajectory examples (instruction, interaction_history as a JSON list
of {step_id, thinking, action, env_feedback}, additional_info at the low level, then the request line).
"""
from __future__ import annotations

import json

from era_ros.contract.action_space import ANGLE_RANGE, ANGLE_UNIT_DEG, COLORS, POSITION_RANGE, Skill
from era_ros.contract.messages import HIGH, LOW, ObjectState
from era_ros.agent_framework.response import ACTION_END, ACTION_START, THINK_END, THINK_START
from era_ros.agent_framework.visual_description import left_to_right

REQUEST = ("Based on the above information, please provide the action for the next step to complete the task. "
           "Think, then act.")

_HIGH_LEVEL = f"""## You are a robot operating in a home. Given a task, you must accomplish the task using a defined set of actions to achieve the desired outcome.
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
## The available action id (0 - {{last_id}}) and action names are: {{skill_set}}.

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
- Include the thinking process between {THINK_START} and {THINK_END}.
- Include only the target action in {ACTION_START} and {ACTION_END}, i.e., the content inside should be nothing more than [action_id, 'action_name'], where the action id is an integer and the action name is the corresponding name. Do not include any other text, such as quotation marks."""

_POSITIONS = f"[{POSITION_RANGE[0]}, {POSITION_RANGE[1]}]"
_LOW_LEVEL = f"""## You are a Franka Panda robot with a parallel gripper. You can perform various tasks and output a sequence of gripper actions to accomplish a given task with images of your status. The input space, output action space and color space are defined as follows:

** Input Space **
- Each input object is represented as a 3D discrete position in the following format: [X, Y, Z].
- There is a red XYZ coordinate frame located in the top-left corner of the table. The X-Y plane is the table surface.
- The allowed range of X, Y, Z is {_POSITIONS}.
- Objects are ordered by Y in ascending order.

** Output Action Space **
- Each output action is represented as a 7D discrete gripper action in the following format: [X, Y, Z, Roll, Pitch, Yaw, Gripper state].
- X, Y, Z are the 3D discrete position of the gripper in the environment. It follows the same coordinate system as the input object coordinates.
- The allowed range of X, Y, Z is {_POSITIONS}.
- Roll, Pitch, Yaw are the 3D discrete orientation of the gripper in the environment, represented as discrete Euler Angles.
- The allowed range of Roll, Pitch, Yaw is [{ANGLE_RANGE[0]}, {ANGLE_RANGE[1]}] and each unit represents {ANGLE_UNIT_DEG:g} degrees.
- Gripper state is 0 for close and 1 for open.

** Color space **
- Each object can be described using one of the colors below:
[{", ".join(f'"{c}"' for c in COLORS)}],

** Generation Guide **
- Include the thinking process between {THINK_START} and {THINK_END}
- Include only the target action in {ACTION_START} and {ACTION_END}, i.e. the content inside {ACTION_START} and {ACTION_END} should be nothing more than the 7-DoF vector. Do not include any other thing, such as ''."""


# How the {SKILL SET} writes each skill. "paper": [id, 'name'], as the action is written. "named" (ours, not
# the paper's, which fixes the template but not the entry): the id once more after the name, "[13, 'turn
# off the ButterKnife'] (id 13)". To act, a model knows the name it wants and must give its id; in the
# paper's entry the id stands before the name, so it must find the name and reach back, a reverse lookup a
# pretrained 135 M model did not learn in 72 steps (0/24), where reading the id after a found name, a
# forward copy, it learnt in 15 (16/16; issue 46). The plan of a trajectory-augmented thought then quotes
# the entry the same way ("Turn off the ButterKnife (id 13)"), right before the action that uses it.
SKILL_LISTS = ("paper", "named")


def skill_entry(skill: Skill, style: str = "paper") -> str:
    entry = f"[{skill.id}, '{skill.name}']"
    return entry if style == "paper" else f"{entry} (id {skill.id})"


def format_skill_set(skills: list[Skill], style: str = "paper") -> str:
    """The {SKILL SET} of the high-level prompt, each skill written in ``style`` (SKILL_LISTS)."""
    if style not in SKILL_LISTS:
        raise ValueError(f"skill list style must be one of {', '.join(SKILL_LISTS)}, not {style!r}")
    return "[" + ", ".join(skill_entry(s, style) for s in skills) + "]"


def system_prompt(level: str, skills: list[Skill] | None = None, skill_list: str = "paper") -> str:
    if level == HIGH:
        if not skills:
            raise ValueError("the high-level system prompt needs the episode's skill set")
        return _HIGH_LEVEL.format(last_id=len(skills) - 1, skill_set=format_skill_set(skills, skill_list))
    if level == LOW:
        return _LOW_LEVEL
    raise ValueError(f"level must be {HIGH!r} or {LOW!r}, got {level!r}")


def history_entry(step_id: int, thinking: str, action: str, env_feedback: str) -> dict:
    """One element of interaction_history, keys in the order of the paper's examples."""
    return {"step_id": int(step_id), "thinking": thinking, "action": action, "env_feedback": env_feedback}


def additional_info(objects: list[ObjectState]) -> str:
    """The low-level object list: grid positions numbered by ascending Y, as the system prompt promises
    (the same order as the visual description, so "object 1" is the leftmost object described)."""
    return json.dumps({f"object {i}": [int(v) for v in o.grid] for i, o in enumerate(left_to_right(objects), start=1)})


def user_prompt(instruction: str, interaction_history: list[dict], additional_info: str | None = None) -> str:
    """The text part of a turn's input (the image travels beside it); additional_info only at the low level."""
    lines = [f"instruction: {instruction}",
             f"interaction_history: {json.dumps(interaction_history, ensure_ascii=False)}"]
    if additional_info is not None:
        lines.append(f"additional_info: {additional_info}")
    lines.append(REQUEST)
    return "\n".join(lines)
