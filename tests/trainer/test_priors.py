"""Every prior's samples against the paper's formats, field by field, from bags recorded through the graph
(tests/trainer/conftest.py): tags, keys, left-to-right order and grid coordinates from the ground truth."""
from __future__ import annotations

import base64
import io
import json
import re
import shutil

import numpy as np
import pytest
from PIL import Image

from era_ros.bags.reader import read_bag
from era_ros.contract.action_space import Skill
from era_ros.contract.messages import HIGH, LOW, AgentAction, KIND_SKILL
from era_ros.agent_framework.prompts import REQUEST, history_entry, system_prompt
from era_ros.agent_framework.response import THINK_END, THINK_START, ACTION_END, ACTION_START, parse_response
from era_ros.agent_framework.visual_description import PREFIX
from sim_node.expert_node import FIRST_STEP
from trainer.cli import register
from trainer.datasets import DatasetConfig, build_prior, load_episodes
from trainer.priors.raw import TrajectoryConfig
from trainer.priors.renumbered import renumber_text
from trainer.priors.env_anchored import (ABSOLUTE, ACTION_IDS, COMBINED, MASK, MASKED_ACTION, RELATIVE, REORDERING,
                                        EnvAnchoredConfig, PlanFileError, load_plans)
from trainer.priors.external import OPENO1, SPACETHINKER, ExternalDataError, load_external
from trainer.priors.traj_aug import PromptedAnnotator, TurnContext, augmentation_prompt
from trainer.sample import ENV_ANCHORED, EXTERNAL, RAW, TRAJ_AUG

_AUG = re.compile(re.escape(THINK_START) + r"visual_description: (.*) reasoning_and_reflection: (.*) "
                  r"language_plan: (.*)" + re.escape(THINK_END + ACTION_START) + r"(.*)" + re.escape(ACTION_END),
                  re.DOTALL)
_PHRASE = re.compile(r"(?:^|, and |, | and )(an?) (\w+) (.+?) at \[(\d+), (\d+), (\d+)\]")


@pytest.fixture(scope="module")
def episodes(recorded_bags):
    return {level: read_bag(bag) for level, bag in recorded_bags.items()}


def _by_episode(samples):
    out = {}
    for s in samples:
        out.setdefault(s.episode_id, []).append(s)
    return out


@pytest.mark.parametrize("level", [LOW, HIGH])
def test_raw_samples_are_the_agents_prompts_and_the_experts_responses(episodes, level):
    samples = _by_episode(build_prior(RAW, episodes[level]))
    assert len(samples) == 2
    for ep in episodes[level]:
        turns, mine = ep.turns(), samples[ep.episode_id]
        assert [s.step for s in mine] == list(range(len(turns)))
        for t, s in zip(turns, mine):
            assert s.system == system_prompt(level, ep.task.skills)
            assert np.array_equal(s.image, t.observation.image)
            assert s.response == t.action.raw_text and (s.prior, s.level) == (RAW, level)
            lines = s.user.split("\n")
            assert lines[0] == f"instruction: {ep.task.instruction}" and lines[-1] == REQUEST
            history = json.loads(lines[1].removeprefix("interaction_history: "))
            if t.observation.step == 0:
                assert history == [] and s.response.startswith(THINK_START + FIRST_STEP)
            else:
                prev = turns[t.observation.step - 1]
                parsed = parse_response(prev.action.raw_text, level, ep.task.skills)
                assert history == [history_entry(prev.observation.step, parsed.thought, parsed.action_text, prev.feedback)]
                assert list(history[0]) == ["step_id", "thinking", "action", "env_feedback"]
            if level == LOW:
                info = json.loads(lines[2].removeprefix("additional_info: "))
                truth = sorted(t.state.objects_left_to_right, key=lambda o: o.position[1])
                assert list(info) == [f"object {i}" for i in range(1, len(truth) + 1)]
                assert list(info.values()) == [list(o.grid) for o in truth]
            else:
                assert len(lines) == 3


@pytest.mark.parametrize("level", [LOW, HIGH])
def test_trajectory_augmented_fields(episodes, level):
    samples = _by_episode(build_prior(TRAJ_AUG, episodes[level]))
    for ep in episodes[level]:
        turns = ep.turns()
        for i, (t, s) in enumerate(zip(turns, samples[ep.episode_id], strict=True)):
            m = _AUG.fullmatch(s.response)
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
                prev = _AUG.fullmatch(samples[ep.episode_id][i - 1].response).groups()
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
    reflection = _AUG.fullmatch(samples[1].response).group(2)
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


_PAIR = re.compile(r"\[(\d+), '([^']*)'\]")


@pytest.mark.parametrize("prior", [RAW, TRAJ_AUG])
def test_renumbered_copies_shuffle_the_skill_list_and_every_id_follows_it(episodes, prior):
    config = DatasetConfig(trajectory=TrajectoryConfig(renumbered_copies=2))
    plain = build_prior(prior, episodes[HIGH])
    built = build_prior(prior, episodes[HIGH], config=config)
    assert build_prior(prior, episodes[LOW], config=config) == build_prior(prior, episodes[LOW])   # no ids there
    tasks = {ep.episode_id: ep.task for ep in episodes[HIGH]}
    originals = [s for s in built if s.system == system_prompt(HIGH, tasks[s.episode_id].skills)]
    copies = [s for s in built if s not in originals]
    assert originals == plain and len(copies) == 2 * len(plain)   # the originals unchanged, and 2 copies of each
    orders = set()
    for copy in copies:
        original = next(s for s in plain if (s.episode_id, s.step) == (copy.episode_id, copy.step))
        listed = {int(i): name for i, name in _PAIR.findall(copy.system.split("action names are: ")[1].split("\n")[0])}
        assert sorted(listed.values()) == sorted(k.name for k in tasks[copy.episode_id].skills)
        assert sorted(listed) == list(range(len(listed)))
        orders.add(tuple(listed.values()))
        for text, before in ((copy.response, original.response), (copy.user, original.user)):
            pairs = _PAIR.findall(text)
            assert [name for _, name in pairs] == [name for _, name in _PAIR.findall(before)]
            assert all(listed[int(i)] == name for i, name in pairs), text   # each id names its action in this list
        assert _PAIR.sub("", copy.response) == _PAIR.sub("", original.response)   # nothing else changed
        parsed = parse_response(copy.response, HIGH, [Skill(id=i, name=n) for i, n in listed.items()])
        assert parsed.ok and parsed.skill_name == parse_response(original.response, HIGH,
                                                                  tasks[copy.episode_id].skills).skill_name
    assert len(orders) >= 3   # 2 episodes x 2 copies, each its own shuffle


def test_renumbering_rewrites_a_refusal_and_leaves_an_id_outside_the_list():
    new_ids = {25: 3, 26: 0}
    assert renumber_text("action id 25 is 'open the Fridge', not 'put down the object in hand'; "
                         "[26, 'put down the object in hand'] [99, 'fly']", new_ids) == (
        "action id 3 is 'open the Fridge', not 'put down the object in hand'; "
        "[0, 'put down the object in hand'] [99, 'fly']")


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


def _png_b64() -> str:
    buf = io.BytesIO()
    Image.fromarray(np.full((4, 6, 3), 200, np.uint8)).save(buf, format="PNG")
    return base64.b64encode(buf.getvalue()).decode()


def test_external_loader_formats_rows_and_skips_malformed_ones(tmp_path):
    path = tmp_path / "mix.jsonl"
    rows = [json.dumps({"instruction": "How many primes are below 10?", "output": "<Thought>2, 3, 5, 7</Thought><Output>4</Output>"}),
            "{not json",
            json.dumps({"images": [{"bytes": _png_b64(), "path": None}],
                        "messages": [{"role": "system", "content": [{"type": "text", "text": "ignored"}]},
                                     {"role": "user", "content": [{"type": "image"}, {"type": "text", "text": "How far is the cup?"}]},
                                     {"role": "assistant", "content": [{"type": "text", "text": "<think>near</think><answer>1 m</answer>"}]}]}),
            json.dumps({"question": "wrong shape"})]
    path.write_text("\n".join(rows) + "\n")
    errors = []
    openo1, space = load_external([path], errors=errors)
    assert (openo1.prior, openo1.subtype, openo1.level, openo1.image) == (EXTERNAL, OPENO1, HIGH, None)
    assert openo1.user == ("## You are a robot who is great at reasoning. Given a instruction, you must generate a "
                           "thought process and then an output.\n\nQuestion: How many primes are below 10?")
    assert openo1.response == "<Thought>2, 3, 5, 7</Thought><Output>4</Output>"
    assert (space.subtype, space.level, space.image.shape) == (SPACETHINKER, LOW, (4, 6, 3))
    assert space.user == ("## You are a robot who is great at spatial reasoning. Given a instruction, you must "
                          "generate a thought process and then an output.\nQuestion: How far is the cup?")
    assert space.response == "<think>near</think><answer>1 m</answer>"
    assert [e.split(": skipped")[0] for e in errors] == [f"{path}:2", f"{path}:4"]
    parquet = tmp_path / "data.parquet"
    parquet.write_bytes(b"PAR1")
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        with pytest.raises(ExternalDataError, match=r"data\.parquet.*pyarrow"):
            load_external([parquet])


def test_external_rows_are_the_english_part_and_at_most_the_limit(tmp_path):
    from trainer.priors.external import ExternalConfig

    path = tmp_path / "openo1.jsonl"
    english = [{"instruction": f"What is {i} + {i}?", "output": f"{2 * i}"} for i in range(5)]
    chinese = [{"instruction": "三加四等于几？", "output": "7"}, {"instruction": "What is 3 + 4?", "output": "答案是 7"}]
    path.write_text("\n".join(json.dumps(r) for r in english[:3] + chinese + english[3:]) + "\n")
    errors = []
    kept = load_external([path], ExternalConfig(limit=4), errors=errors)
    assert len(kept) == 4 and {s.response for s in kept} < {r["output"] for r in english}
    assert errors == [f"{path}: 2 non-English row(s) left out (english_only)"]
    assert len(load_external([path], ExternalConfig(limit=0, english_only=False), errors=[])) == 7
    assert ExternalConfig().limit == 10_000     # the paper's draw from OpenO1-SFT


def test_corrupt_bag_is_named_and_the_others_still_load(recorded_bags, tmp_path, capsys):
    truncated = tmp_path / "truncated"
    shutil.copytree(recorded_bags[LOW], truncated)
    mcap = next(truncated.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    garbage = tmp_path / "garbage"
    shutil.copytree(recorded_bags[HIGH], garbage)
    next(garbage.glob("*.mcap")).write_bytes(b"not a bag at all" * 64)
    errors = []
    episodes = load_episodes([truncated, recorded_bags[HIGH], garbage], errors)
    assert {e.episode_id for e in episodes} == {e.episode_id for e in read_bag(recorded_bags[HIGH])}
    assert len(errors) == 2 and str(truncated) in errors[0] and str(garbage) in errors[1]

    import argparse
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["dataset", "stats", str(recorded_bags[LOW]), str(garbage), str(recorded_bags[HIGH]), "--json"])
    assert args.func(args) == 0
    out = capsys.readouterr()
    assert str(garbage) in out.err
    data = json.loads(out.out.strip().splitlines()[-1])
    assert data["tokens"].startswith("approximate") and data["episodes"] == 4
    rows = {(r["level"], r["prior"], r["dataset"]): r for r in data["rows"]}
    assert rows[HIGH, RAW, ""]["traj"] == 2 and rows[LOW, TRAJ_AUG, ""]["traj"] == 2
    assert rows[LOW, RAW, ""]["samples"] == sum(len(e.turns()) for e in read_bag(recorded_bags[LOW]))
    assert {k[2] for k in rows if k[1] == ENV_ANCHORED} == {MASKED_ACTION, REORDERING, ABSOLUTE, RELATIVE, COMBINED}
    assert rows[LOW, ENV_ANCHORED, COMBINED]["avg_tokens"] == 1.0
    assert "Avg. Token Len." in out.out and "Masked Action Modeling" in out.out
