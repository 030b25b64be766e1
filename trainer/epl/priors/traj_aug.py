"""Trajectory-augmented priors: the expert's trajectories with a structured thought at every step.

The paper prompts GPT-4o for z_t = (visual description, reflection, step-level plan) with the
instruction, the current image, the action history and the current action (and the episode's plan), and
for low-level control replaces the visual description by a rule-based one from simulator ground truth
because GPT-4o's was inaccurate. Our default annotator derives all three fields by rules, and from those
inputs only: a thought that cites what the agent could not know (the task's PDDL subgoals, which objects
the checker counts as targets, what the simulator says is held) teaches the model to state facts it will
never have when deployed. What is held follows from the action history and its feedback; the visual
description is rule-based at both levels (the object table at the low level as in the paper, the view of
the robot's place at the high level, in place of GPT-4o looking at the image). The Annotator protocol is
the seam where a stronger model can be plugged in without touching the builder; PromptedAnnotator does
that with the paper's augmentation prompt.
"""
from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from era_ros.contract.action_space import GRIPPER_CLOSED, GRIPPER_OPEN, parse_skill_name
from era_ros.bags.reader import Episode, RecordedTurn
from era_ros.contract.messages import LOW, AgentAction, ObjectState, TaskInfo
from era_ros.agent_framework.response import ThoughtFields, format_action, format_response, format_thought
from era_ros.agent_framework.visual_description import describe, label, left_to_right
from trainer.epl.priors.raw import TrajectoryConfig, trajectory_samples, usable
from trainer.epl.sample import TRAJ_AUG, Sample

# The sim's refusal wording ("Last action is invalid. <reason>"); the reason is what the reflection cites.
_INVALID = re.compile(r"^\s*last action (?:is|was) invalid\.?\s*", re.IGNORECASE)
# How far (grid units, in X-Y) a gripper keypoint may be from an object and still be "at" it: the expert
# releases into a container or sorter slot up to about 10 units from the receptacle's centre.
NEAR_GRID = 12.0


@dataclass(frozen=True)
class TurnContext:
    """What an annotator may look at for turn ``index``: the whole recorded episode, so the plan can be
    the expert's remaining actions and the reflection can cite the feedback of the last one."""

    task: TaskInfo
    turns: tuple[RecordedTurn, ...]
    index: int

    @property
    def turn(self) -> RecordedTurn:
        return self.turns[self.index]

    @property
    def previous(self) -> RecordedTurn | None:
        return self.turns[self.index - 1] if self.index else None

    @property
    def remaining(self) -> list[AgentAction]:
        """The expert's plan from this turn on: the actions the episode actually went on to execute (a
        refused one changed nothing, so it is not part of the plan)."""
        return [t.action for t in self.turns[self.index:] if t.carried_out]

    def held(self) -> str:
        """What the agent holds by its own history: the object of the last pick-up (high level) or grasp
        (low level: the object nearest the closing keypoint, in that turn's scene) that succeeded and was
        not put down or released since; '' for nothing."""
        held = ""
        for turn in self.turns[:self.index]:
            if not turn.carried_out:
                continue
            if self.task.level == LOW:
                gripper = int(turn.action.vector[6])
                if gripper == GRIPPER_CLOSED and not held:
                    x, y = turn.action.vector[:2]
                    near = _nearest(left_to_right(turn.state.objects_left_to_right) if turn.state else [], x, y, None)
                    held = near.name if near else ""
                elif gripper == GRIPPER_OPEN:
                    held = ""
            else:
                verb, obj = parse_skill_name(turn.action.skill_name) or ("", "")
                if verb == "pick up":
                    held = obj
                elif verb in ("put down", "drop"):
                    held = ""
        return held


class Annotator(Protocol):
    def annotate(self, context: TurnContext) -> ThoughtFields:
        """The turn's visual_description, reasoning_and_reflection and language_plan."""


def _objects(context: TurnContext) -> list[ObjectState]:
    state = context.turn.state
    return left_to_right(state.objects_left_to_right) if state else []


def _nearest(objects: list[ObjectState], x: float, y: float, exclude: ObjectState | None) -> ObjectState | None:
    best = min((o for o in objects if o is not exclude and o.grid[0] >= 0),
               key=lambda o: math.hypot(o.grid[0] - x, o.grid[1] - y), default=None)
    if best is None or math.hypot(best.grid[0] - x, best.grid[1] - y) > NEAR_GRID:
        return None
    return best


def low_level_steps(actions: list[AgentAction], objects: list[ObjectState], held_name: str,
                    gripper: int) -> list[str]:
    """7-D keypoints in words, following the gripper (open/close) and what it carries along the plan;
    objects are named by the rule-based label of the current ground truth."""
    held = next((o for o in objects if o.name == held_name), None)
    out = []
    for a in actions:
        x, y, z = (int(v) for v in a.vector[:3])
        g = int(a.vector[6])
        at = f"[{x}, {y}, {z}]"
        near = _nearest(objects, x, y, held)
        above = f" above the {label(near)}" if near and z > near.grid[2] else ""
        if gripper == GRIPPER_OPEN and g == GRIPPER_CLOSED:
            out.append(f"Lower the gripper to {at} and close it to grasp the {label(near)}" if near
                       else f"Close the gripper at {at}")
            held = near
        elif gripper == GRIPPER_CLOSED and g == GRIPPER_OPEN:
            what = f" to release the {label(held)}" if held else ""
            over = f" over the {label(near)}" if held and near else ""
            out.append(f"Open the gripper at {at}{what}{over}")
            held = None
        elif held:
            out.append(f"Move the {label(held)} to {at}{above}")
        else:
            out.append(f"Move the gripper to {at}{above}")
        gripper = g
    return out


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _sentence_case(text: str) -> str:
    return text[:1].upper() + text[1:]


class RuleAnnotator:
    """Ground truth and feedback in words: nothing a model could get wrong. With ``skill_list`` "named" a
    high-level plan quotes each skill as the named skill list writes it, "Find a Apple (id 4)", so the
    action right after it copies its id from the thought (era_ros.agent_framework.prompts.SKILL_LISTS)."""

    def __init__(self, skill_list: str = "paper"):
        self.skill_list = skill_list

    def annotate(self, context: TurnContext) -> ThoughtFields:
        return ThoughtFields(visual_description=self.visual_description(context),
                             reasoning_and_reflection=self.reasoning_and_reflection(context),
                             language_plan=self.language_plan(context))

    def visual_description(self, context: TurnContext) -> str:
        state = context.turn.state
        if state is None:
            return ""
        if context.task.level == LOW and state.objects_left_to_right:
            return describe(_objects(context))     # the seed's algorithm, re-run on the recorded ground truth
        return state.visual_description

    def _steps(self, context: TurnContext) -> list[str]:
        if context.task.level != LOW:
            quote = (lambda a: f" (id {a.skill_id})") if self.skill_list == "named" else (lambda a: "")
            return [_sentence_case(a.skill_name) + quote(a) for a in context.remaining]
        prev = context.previous
        gripper = int(prev.action.vector[6]) if prev else GRIPPER_OPEN
        return low_level_steps(context.remaining, _objects(context), context.held(), gripper)

    def language_plan(self, context: TurnContext) -> str:
        steps = self._steps(context)
        if context.task.level == LOW:      # the paper's low-level plans put one step per line
            return "\n".join(f"{i}. {s}" for i, s in enumerate(steps, start=1))
        return " ".join(f"{i}. {s}." for i, s in enumerate(steps, start=1))

    def reasoning_and_reflection(self, context: TurnContext) -> str:
        turn, prev = context.turn, context.previous
        parts = []
        if prev is None:
            parts.append(f"This is the first step of the task: {context.task.instruction}")
        else:
            last = format_action(prev.action)
            if turn.observation.last_action_valid:
                parts.append(f"The last action {last} was executed successfully.")
            else:
                reason = _INVALID.sub("", turn.observation.feedback).strip().rstrip(".")
                parts.append(f"The last action {last} was invalid: {reason or 'the environment refused it'}. "
                             "The plan has to account for this.")
            invalid = sum(not t.carried_out for t in context.turns[:context.index])
            parts.append(f"{_count(context.index, 'action')} executed so far, {invalid} of them invalid.")
        held = context.held()
        if context.task.level == LOW:
            thing = next((o for o in _objects(context) if o.name == held), None)
            parts.append(f"The gripper holds the {label(thing)}." if thing else "The gripper holds nothing.")
        else:
            parts.append(f"I am holding the {held}." if held else "My hand is empty.")
        steps = self._steps(context)
        if steps:
            first = steps[0][:1].lower() + steps[0][1:]
            parts.append(f"Next I will {first}; {_count(len(steps), 'action')} left in the plan.")
        return " ".join(parts)


def augmentation_prompt(context: TurnContext) -> str:
    """The paper's GPT-4o prompt (appendix "Prompt for Generating Reasoning Augmentation") for this turn;
    the multi-step plan is the episode's whole expert action sequence."""
    plan = "\n".join(f"{i}. {format_action(t.action)}" for i, t in enumerate(context.turns, start=1))
    return (f"For the following task: {context.task.instruction}\n"
            f"You have generated the following multi-step plan to complete the task:\n{plan}\n"
            f"You have executed the first {context.index} actions of the plan. "
            f"The next action to be executed is {format_action(context.turn.action)}. "
            'Now you need to follow the multi-step plan to generate the next multi-step plan including '
            '"visual_state_description", "reasoning_and_reflection", and "language_plan" in the format of a '
            "JSON object. Make sure the step number in the language plan starts from 1.")


class PromptedAnnotator:
    """A stronger model as annotator: ``generate(prompt, image) -> text`` (GPT-4o in the paper) gets the
    augmentation prompt and answers with the JSON object it asks for."""

    def __init__(self, generate: Callable[[str, np.ndarray], str]):
        self.generate = generate

    def annotate(self, context: TurnContext) -> ThoughtFields:
        text = self.generate(augmentation_prompt(context), context.turn.observation.image)
        start, end = text.find("{"), text.rfind("}")
        try:
            value = json.loads(text[start:end + 1]) if 0 <= start < end else None
        except json.JSONDecodeError:
            value = None
        if not isinstance(value, dict):
            raise ValueError(f"the annotator's answer for {context.turn.observation.episode_id} step "
                             f"{context.turn.observation.step} is not a JSON object: {text[:120]!r}")
        plan = value.get("language_plan", "")
        if isinstance(plan, list):
            plan = " ".join(str(p) for p in plan)
        return ThoughtFields(visual_description=str(value.get("visual_state_description", "")),
                             reasoning_and_reflection=str(value.get("reasoning_and_reflection", "")),
                             language_plan=str(plan))


def build_traj_aug(episodes: Iterable[Episode], config: TrajectoryConfig | None = None,
                   annotator: Annotator | None = None) -> list[Sample]:
    config = config or TrajectoryConfig()
    annotator = annotator or RuleAnnotator(config.context.skill_list)
    samples = []
    for ep in episodes:
        if not usable(ep, config):
            continue
        turns = tuple(ep.turns())
        responses = [format_response(format_thought(annotator.annotate(TurnContext(ep.task, turns, i))),
                                     format_action(t.action)) for i, t in enumerate(turns)]
        samples += trajectory_samples(ep, responses, TRAJ_AUG, config)
    return samples
