"""Raw trajectory samples against the paper's formats, from bags recorded through the graph
(tests/trainer/conftest.py): the agent's own prompts, the expert's responses."""
from __future__ import annotations

import json

import numpy as np
import pytest

from era_ros.contract.messages import HIGH, LOW
from era_ros.agent_framework.prompts import REQUEST, history_entry, system_prompt
from era_ros.agent_framework.response import THINK_START, parse_response
from sim_node.expert_node import FIRST_STEP
from trainer.epl.datasets import build_prior
from trainer.epl.sample import RAW
from tests.trainer.epl.priors.helpers import by_episode


@pytest.mark.parametrize("level", [LOW, HIGH])
def test_raw_samples_are_the_agents_prompts_and_the_experts_responses(episodes, level):
    samples = by_episode(build_prior(RAW, episodes[level]))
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
