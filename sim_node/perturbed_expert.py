"""Mistakes for the scripted expert: now and then an action the simulator refuses, then the repair.

The paper's raw trajectories show the agent reading "Last action is invalid. Robot is currently holding
Plate" and replanning. A flawless expert never produces such a turn, so no demonstration teaches the
reflection on an error. Each mistake here is one an agent commonly makes and one the simulator refuses
before it touches the world — picking up with a full hand, putting down with an empty one, reaching for
something that is not close, driving the gripper into the table — so the episode goes on from the same
state, the expert's plan still fits, and the next turn repairs it. A mistake is only made when the step
limit leaves room for it and the rest of the plan, so the expert's success rate is kept.
"""
from __future__ import annotations

import random
from dataclasses import dataclass, field, replace

from era_ros.contract.action_space import skill_name
from era_ros.contract.messages import HIGH, KIND_SKILL, AgentAction
from sim_node.simulator import ExpertStep, Simulator


@dataclass
class MistakeConfig:
    mistake_rate: float = field(default=0.0, metadata={
        "help": "chance of a refused mistake at a turn where the step limit leaves room (0: a flawless expert)"})
    mistake_seed: int = field(default=0, metadata={"help": "seed of the mistakes (mixed with the episode id)"})


def refused_mistake(sim: Simulator, expert: ExpertStep, rng: random.Random) -> AgentAction | None:
    """An action the simulator refuses in its current state instead of the expert's, or None where the
    step limit has no room for one more step (or no kind of mistake applies)."""
    if sim.step_count + 1 + len(expert.plan) > sim.max_steps:
        return None
    if sim.level != HIGH:
        x, y, _, *rest = expert.action.vector   # the expert's keypoint, driven into the table
        vector = (x, y, 0.0, *rest)
        return replace(expert.action, vector=vector)
    scene, skills = sim.scene, {s.name: s for s in sim.skills()}
    pickable = [t for t in scene.things.values() if t.pickable and t.name != scene.held]
    if scene.held:    # a second object while the hand is full
        names = [skill_name("pick up", t.name) for t in pickable]
    else:             # putting down from an empty hand, or picking up what is not close
        far = [t for t in pickable if t.name not in scene.carried() and scene.place_of(t) != scene.robot_place]
        names = [skill_name("put down")] + [skill_name("pick up", t.name) for t in far]
    names = [n for n in names if n in skills]
    if not names:
        return None
    skill = skills[rng.choice(names)]
    return AgentAction(expert.action.episode_id, expert.action.step, "", KIND_SKILL, skill_id=skill.id,
                       skill_name=skill.name, parse_ok=True)
