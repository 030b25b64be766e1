"""Renumbered skill lists: every id of a copied sample follows the shuffled list."""
from __future__ import annotations

import re

import pytest

from era_ros.contract.action_space import Skill
from era_ros.contract.messages import HIGH, LOW
from era_ros.agent_framework.prompts import system_prompt
from era_ros.agent_framework.response import parse_response
from trainer.epl.datasets import DatasetConfig, build_prior
from trainer.epl.priors.raw import TrajectoryConfig
from trainer.epl.priors.renumbered import renumber_text
from trainer.epl.sample import RAW, TRAJ_AUG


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
