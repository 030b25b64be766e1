"""Environment-anchored samples against the paper's formats, from bags recorded through the graph:
masked actions, reordering, id lookups and grounding answers from the ground truth."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

from era_ros.contract.messages import HIGH, LOW
from era_ros.agent_framework.prompts import system_prompt
from trainer.epl.datasets import DatasetConfig, build_prior
from trainer.epl.priors.env_anchored import (ABSOLUTE, ACTION_IDS, COMBINED, MASK, MASKED_ACTION, RELATIVE, REORDERING,
                                        EnvAnchoredConfig, PlanFileError, load_plans)
from trainer.epl.sample import ENV_ANCHORED


def test_masked_action_modeling_and_reordering(episodes):
    samples = build_prior(ENV_ANCHORED, episodes[HIGH])
    for ep in episodes[HIGH]:
        truth = [t.action.skill_name for t in ep.turns()]
        mine = [s for s in samples if s.episode_id == ep.episode_id]
        masked = [s for s in mine if s.subtype == MASKED_ACTION]
        assert len(masked) == len(truth)                      # one per position by default
        head = f'You are a household assistant. You are given an instruction: "{ep.task.instruction}" and an incomplete action sequence: '
        for t, s in enumerate(masked):
            assert s.image is None and s.system == "" and s.level == HIGH
            assert s.user.startswith(head) and s.user.endswith(". Please identify the missing action to complete the sequence.")
            shown = json.loads(s.user[len(head):-len(". Please identify the missing action to complete the sequence.")])
            assert shown == truth[:t] + [MASK] + truth[t + 1:]
            assert s.response.startswith(f'To complete the logical chain for the instruction "{ep.task.instruction}"')
            assert f"{t + 1}. **{MASK}**: This is the missing action that needs to be identified." in s.response
            assert s.response.endswith(f'the missing action is "{truth[t]}". The complete and correct sequence is: '
                                       f"{json.dumps(truth)}.")
        (reorder,) = [s for s in mine if s.subtype == REORDERING]
        head = f'You are a household assistant. You are given the instruction: "{ep.task.instruction}" The randomized action sequences are '
        tail = ". Your task is to generate the correct sequence of actions to accomplish the instruction."
        assert reorder.user.startswith(head) and reorder.user.endswith(tail)
        shuffled = json.loads(reorder.user[len(head):-len(tail)])
        assert sorted(shuffled) == sorted(truth) and shuffled != truth
        assert reorder.response.endswith(f'\n\nAs a household assistant, to accomplish the instruction "{ep.task.instruction}", '
                                         f"the correct sequence of actions is: {json.dumps(truth)}.")


def test_coordinate_grounding_answers_are_the_ground_truth(episodes):
    samples = build_prior(ENV_ANCHORED, episodes[LOW])
    assert {s.subtype for s in samples} == {ABSOLUTE, RELATIVE, COMBINED}
    ordinals = ["", "second ", "third ", "fourth ", "fifth "]
    states = {(ep.episode_id, step): st for ep in episodes[LOW] for step, st in ep.states.items()}
    images = {(ep.episode_id, step): o.image for ep in episodes[LOW] for step, o in ep.observations.items()}
    seen = set()
    for s in samples:
        objs = sorted(states[s.episode_id, s.step].objects_left_to_right, key=lambda o: o.position[1])
        grid = {f"[{o.grid[0]}, {o.grid[1]}, {o.grid[2]}]": o for o in objs}
        named = {f"{o.color} {o.type}": o for o in objs}
        rel = {f"{ordinals[i]}leftmost": o for i, o in enumerate(objs)} | \
              {f"{ordinals[i]}rightmost": o for i, o in enumerate(reversed(objs))}
        assert np.array_equal(s.image, images[s.episode_id, s.step]) and s.system == ""
        if m := re.fullmatch(r"What is the 3D coordinate of the (.+)\?", s.user):
            kind = "abs_coord"
            assert grid[s.response] is named[m.group(1)]
        elif m := re.fullmatch(r"What object is located at (\[\d+, \d+, \d+\])\?", s.user):
            kind = "abs_object"
            o = grid[m.group(1)]
            assert s.response == f"The {o.color} {o.type}"
        elif m := re.fullmatch(r"What is the 3D location of the (.+) object\?", s.user):
            kind = "relative"
            assert grid[s.response] is rel[m.group(1)]
        else:
            m = re.fullmatch(r"Is the object located at (\[\d+, \d+, \d+\]) the (.+) in the scene\?", s.user)
            kind = "combined_" + s.response
            assert s.response == ("Yes" if rel[m.group(2)] is grid[m.group(1)] else "No")
        seen.add(kind)
        assert s.subtype == {"abs_coord": ABSOLUTE, "abs_object": ABSOLUTE, "relative": RELATIVE}.get(kind, COMBINED)
    assert seen == {"abs_coord", "abs_object", "relative", "combined_Yes", "combined_No"}


def test_plan_files_widen_the_masked_action_pool_beyond_the_demonstrations(episodes, tmp_path):
    demo = [t.action.skill_name for t in episodes[HIGH][0].turns()]
    plans = tmp_path / "plans.jsonl"
    rows = [{"episode_id": "p0", "instruction": "Put a washed apple in the fridge.",
             "actions": ["find a Apple", "pick up the Apple", "find a Fridge", "put down the object in hand"]},
            {"episode_id": "p1", "instruction": episodes[HIGH][0].task.instruction, "actions": demo}]  # a repeat
    plans.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    alone = build_prior(ENV_ANCHORED, episodes[HIGH])
    both = build_prior(ENV_ANCHORED, episodes[HIGH], plans=[plans])
    added = [s for s in both if s.episode_id == "p0"]
    assert len(both) == len(alone) + len(added) and not any(s.episode_id == "p1" for s in both)
    assert [s.subtype for s in added] == [MASKED_ACTION] * 4 + [REORDERING]
    assert added[2].response.endswith('the missing action is "find a Fridge". The complete and correct sequence '
                                      f'is: {json.dumps(rows[0]["actions"])}.')


def test_action_id_lookups_ask_the_episodes_own_numbered_skill_set(episodes, tmp_path):
    demo = episodes[HIGH][0]
    skills = [[0, "find a Apple"], [1, "find a Fridge"], [2, "pick up the Apple"], [3, "put down the object in hand"]]
    plans = tmp_path / "plans.jsonl"
    plans.write_text(json.dumps({"episode_id": "p0", "instruction": "Put an apple in the fridge.",
                                 "actions": [name for _, name in skills], "skills": skills}) + "\n"
                     + json.dumps({"episode_id": "p1", "instruction": "Slice a bread.",        # no skill set:
                                   "actions": ["find a Bread", "slice the Bread"]}) + "\n"   # no lookups
                     + json.dumps({"episode_id": "p2", "instruction": "Put an apple in the fridge.",   # a repeat,
                                   "actions": [name for _, name in skills],       # but another skill set:
                                   "skills": [[i + 5, name] for i, name in skills]}) + "\n")  # lookups only
    default = build_prior(ENV_ANCHORED, [demo], plans=[plans])
    assert not [s for s in default if s.subtype == ACTION_IDS]   # off by default: not one of the paper's
    config = DatasetConfig(env_anchored=EnvAnchoredConfig(id_lookups_per_plan=2, ids_per_lookup=3))
    lookups = [s for s in build_prior(ENV_ANCHORED, [demo], plans=[plans], config=config) if s.subtype == ACTION_IDS]
    assert sorted(s.episode_id for s in lookups) == sorted([demo.episode_id] * 2 + ["p0"] * 2 + ["p2"] * 2)
    built = build_prior(ENV_ANCHORED, [demo], plans=[plans], config=config)
    assert not [s for s in built if s.episode_id == "p2" and s.subtype != ACTION_IDS]   # its sequence is p0's
    by_plan = {plan.episode_id: plan.skills for plan in load_plans([plans])} | {demo.episode_id: demo.task.skills}
    for s in lookups:
        numbered = by_plan[s.episode_id]
        assert s.system == system_prompt(HIGH, list(numbered)) and s.image is None and s.prior == ENV_ANCHORED
        asked = re.findall(r"'([^']+)'", s.user)
        answers = re.findall(r"Next I will (.+?): \[(\d+), '(.+?)'\]\.", s.response)
        assert len(asked) == 3 == len(set(asked)) and [a[0] for a in answers] == [a[2] for a in answers] == asked
        ids = {k.name: k.id for k in numbered}
        assert [int(a[1]) for a in answers] == [ids[name] for name in asked]


@pytest.mark.parametrize("line, why", [
    ('{"episode_id": "x", "instruction": "Do it.", "actions": ["find a Mug"], "skills": [[0]]}',
     "'skills' must be a list of [id, name] pairs"),
    ('{"episode_id": "x", "instruction": "Do it."}', "missing field 'actions'"),
    ('{"episode_id": "x", "instruction": "Do it.", "actions": []}', "non-empty list of skill names"),
    ('{"episode_id": "x", "instruction": "Do it.", "actions": ["find a Mug", 3]}', "non-empty list of skill names"),
    ("not json", "Expecting value"),
])
def test_a_malformed_plan_line_is_refused_naming_file_and_line(tmp_path, line, why):
    path = tmp_path / "plans.jsonl"
    path.write_text('{"episode_id": "ok", "instruction": "Do it.", "actions": ["find a Mug"]}\n' + line + "\n")
    with pytest.raises(PlanFileError, match=re.escape(f"{path}:2: not a plan (") + ".*" + re.escape(why)):
        load_plans([path])


def test_grounding_keeps_the_papers_ratio_of_question_types(episodes):
    samples = build_prior(ENV_ANCHORED, episodes[LOW])
    counts = [sum(s.subtype == kind for s in samples) for kind in (ABSOLUTE, RELATIVE, COMBINED)]
    assert counts[2] == 2 * counts[0]                          # 8,888 = 2 x 4,444
    assert abs(counts[1] / counts[0] - 2000 / 4444) < 2 / counts[0]
    # a frame's questions keep their order after the subsampling
    mine = [s for s in samples if s.episode_id == episodes[LOW][0].episode_id]
    assert [s.step for s in mine] == sorted(s.step for s in mine)
