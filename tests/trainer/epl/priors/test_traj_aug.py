"""Trajectory-augmented samples against the paper's formats, from bags recorded through the graph: the
structured thought's fields, what it may know, and its reflection on a refused action."""
from __future__ import annotations

import json
import re

import pytest

from era_ros.contract.messages import HIGH, LOW, AgentAction, KIND_SKILL
from era_ros.agent_framework.response import THINK_END, THINK_START, parse_response
from era_ros.agent_framework.visual_description import PREFIX
from trainer.epl.datasets import DatasetConfig, build_prior
from trainer.epl.priors.raw import TrajectoryConfig
from trainer.epl.priors.traj_aug import PromptedAnnotator, TurnContext, augmentation_prompt
from trainer.epl.sample import TRAJ_AUG
from tests.trainer.epl.priors.helpers import AUGMENTED, by_episode

_PHRASE = re.compile(r"(?:^|, and |, | and )(an?) (\w+) (.+?) at \[(\d+), (\d+), (\d+)\]")


@pytest.mark.parametrize("level", [LOW, HIGH])
def test_trajectory_augmented_fields(episodes, level):
    samples = by_episode(build_prior(TRAJ_AUG, episodes[level]))
    for ep in episodes[level]:
        turns = ep.turns()
        for i, (t, s) in enumerate(zip(turns, samples[ep.episode_id], strict=True)):
            m = AUGMENTED.fullmatch(s.response)
            assert m, s.response
            visual, reflection, plan, action = m.groups()
            remaining = [u.action for u in turns[i:]]
            if level == LOW:
                assert action == "[" + ", ".join(str(int(v)) for v in t.action.vector) + "]"
                truth = sorted(t.state.objects_left_to_right, key=lambda o: o.position[1])
                assert visual.startswith(PREFIX) and visual.endswith(".")
                phrases = _PHRASE.findall(visual[len(PREFIX):-1])
                assert [(c, ty, (int(x), int(y), int(z))) for _, c, ty, x, y, z in phrases] == \
                       [(o.color, o.type, tuple(o.grid)) for o in truth]
                assert all(a == ("an" if c[0] in "aeiou" else "a") for a, c, *_ in phrases)
                steps = plan.split("\n")
                assert [st.split(". ", 1)[0] for st in steps] == [str(k) for k in range(1, len(remaining) + 1)]
                for st, a in zip(steps, remaining):   # every step names its keypoint in grid units
                    assert "[" + ", ".join(str(int(v)) for v in a.vector[:3]) + "]" in st
            else:
                assert action == f"[{t.action.skill_id}, '{t.action.skill_name}']"
                assert visual == t.state.visual_description
                assert plan == " ".join(f"{k}. {a.skill_name[0].upper()}{a.skill_name[1:]}."
                                        for k, a in enumerate(remaining, start=1))
            if i == 0:
                assert reflection.startswith(f"This is the first step of the task: {ep.task.instruction}")
            else:
                assert reflection.startswith(f"The last action {parse_response(turns[i - 1].action.raw_text, level).action_text}"
                                             " was executed successfully.")
                history = json.loads(s.user.split("\n")[1].removeprefix("interaction_history: "))
                prev = AUGMENTED.fullmatch(samples[ep.episode_id][i - 1].response).groups()
                assert history[0]["thinking"] == (f"visual_description: {prev[0]} reasoning_and_reflection: "
                                                  f"{prev[1]} language_plan: {prev[2]}")
            assert not any(goal in s.response for goal in t.state.subgoals)   # no PDDL predicate in a thought


def test_thoughts_use_only_what_the_agent_could_know(episodes):
    """The paper's annotator sees the instruction, the image, the action history and the current action.
    Ground truth only the simulator has (subgoals, target objects, the held object) is overwritten with
    other values: not one thought may change."""
    import copy
    import dataclasses

    for level in (LOW, HIGH):
        altered = copy.deepcopy(episodes[level])
        for ep in altered:
            for step, state in ep.states.items():
                ep.states[step] = dataclasses.replace(state, subgoals=["secretPredicate(a, b)"],
                                                      subgoals_satisfied=[step % 2 == 0], target_objects=["secret_1"],
                                                      held_object="SecretThing")
        before = [x.response for x in build_prior(TRAJ_AUG, episodes[level])]
        after = [x.response for x in build_prior(TRAJ_AUG, altered)]
        assert after == before and not any("ecret" in r for r in after)


def test_reflection_cites_the_reason_of_an_invalid_action():
    """An invalid skill from the real simulator (no expert makes one); the next turn's reflection says why."""
    from era_ros.bags.reader import Episode
    from sim_node.suites import make_simulator

    sim = make_simulator(HIGH, image_size=32)
    try:
        task, obs = sim.reset("base", 0)
        ep = Episode(task.episode_id, "/", "sim", task=task)
        skills = sim.skills()
        put_down = next(s for s in skills if s.name == "put down the object in hand")
        actions = [AgentAction(task.episode_id, 0, "", kind=KIND_SKILL, skill_id=put_down.id,
                               skill_name=put_down.name, parse_ok=True)]
        while True:
            ep.observations[obs.step], ep.states[obs.step] = obs, sim.sim_state()
            if obs.done:
                break
            action = actions.pop(0) if actions else sim.expert().action
            ep.actions[obs.step] = action
            obs = sim.step(action)
    finally:
        sim.close()
    assert ep.success and not ep.observations[1].last_action_valid
    samples = {s.step: s for s in build_prior(TRAJ_AUG, [ep])}
    assert 0 not in samples     # the refused action is history, not a target
    reflection = AUGMENTED.fullmatch(samples[1].response).group(2)
    reason = ep.observations[1].feedback.split("invalid.", 1)[1].strip()
    assert reflection.startswith(f"The last action [{put_down.id}, '{put_down.name}'] was invalid: {reason}.")
    assert "1 action executed so far, 1 of them invalid." in reflection
    assert f"'{put_down.name}'" in json.loads(samples[1].user.split("\n")[1].removeprefix("interaction_history: "))[0]["action"]
    assert samples[1].response.count(put_down.name) == 1      # cited in the reflection, not planned again
    both = build_prior(TRAJ_AUG, [ep], config=DatasetConfig(trajectory=TrajectoryConfig(refused_as_targets=True)))
    assert [s.step for s in both] == [0] + sorted(samples)


def test_a_plugged_annotator_replaces_the_rules_without_changing_the_builder(episodes):
    asked = []

    def model(prompt, image):
        asked.append(prompt)
        return 'Sure: {"visual_state_description": "V", "reasoning_and_reflection": "R", "language_plan": ["1. a", "2. b"]}'

    ep = episodes[HIGH][0]
    samples = build_prior(TRAJ_AUG, [ep], annotator=PromptedAnnotator(model))
    assert samples[0].response.startswith(f"{THINK_START}visual_description: V reasoning_and_reflection: R "
                                          f"language_plan: 1. a 2. b{THINK_END}")
    turns = tuple(ep.turns())
    assert asked[1] == augmentation_prompt(TurnContext(ep.task, turns, 1))
    assert asked[1].startswith(f"For the following task: {ep.task.instruction}\nYou have generated the following "
                               f"multi-step plan to complete the task:\n1. [{turns[0].action.skill_id}, ")
    assert "You have executed the first 1 actions of the plan. The next action to be executed is " in asked[1]


def test_with_the_named_skill_list_the_plan_quotes_the_id_its_action_then_uses(episodes):
    """The named list writes each id after its name, and the plan's first step quotes the entry the action
    right after it takes (renumbered copies renumber the quotes with the list)."""
    from era_ros.agent_framework.context import ContextConfig

    config = DatasetConfig(trajectory=TrajectoryConfig(context=ContextConfig(skill_list="named"), renumbered_copies=1))
    samples = build_prior(TRAJ_AUG, episodes[HIGH], config=config)
    assert samples and all("(id " in s.system for s in samples)
    for s in samples:
        fields = AUGMENTED.match(s.response)
        first = re.match(r"1\. (.+?) \(id (\d+)\)\.", fields[3])
        action = re.match(r"\[(\d+), '([^']*)'\]", fields[4])
        assert first and action and first[2] == action[1] and first[1].lower() == action[2].lower(), s.response
        assert f"[{action[1]}, '{action[2]}'] (id {action[1]})" in s.system   # the entry the quote copies
