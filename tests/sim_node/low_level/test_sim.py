import numpy as np
import pytest

from era_ros.contract.messages import LOW
from era_ros.agent_framework.visual_description import describe, left_to_right
from sim_node.low_level.tasks import FAMILIES

from tests.sim_node.helpers import physics_digest, vector_action


def test_reset_reports_objects_in_the_prompts_order(low_sim):
    info, obs = low_sim.reset("spatial", 2)
    assert info.level == LOW and info.split == "unseen" and info.max_steps == 15 and info.skills == []
    ys = [o.position[1] for o in obs.objects]
    assert ys == sorted(ys)
    assert len({o.name for o in obs.objects}) == len(obs.objects)
    for o in obs.objects:
        assert all(0 <= g <= 99 for g in o.grid)
    assert obs.image.shape == (48, 48, 3) and obs.image.dtype == np.uint8 and obs.image.std() > 0


def test_sim_state_has_the_rule_based_description(low_sim):
    low_sim.reset("base", 0)
    state = low_sim.sim_state()
    assert state.visual_description == describe(left_to_right(state.objects_left_to_right))
    assert state.visual_description.startswith("From left to right, I can see ")
    assert set(state.target_objects) <= {o.name for o in state.objects_left_to_right}
    assert state.gripper_position is not None and state.held_object == ""
    assert len(state.subgoals) == len(state.subgoals_satisfied) >= 1


@pytest.mark.parametrize("vector, reason", [([50, 50, 10, 0, 60, 60, 1], "below the table"),
                                            ([99, 99, 99, 0, 60, 60, 1], "out of the arm's reach"),
                                            ([50, 50, 30, 0, 60, 60, 7], "Gripper")])
def test_invalid_actions_count_a_step_and_change_nothing(low_sim, vector, reason):
    low_sim.reset("base", 1)
    before = physics_digest(low_sim)
    obs = low_sim.step(vector_action(low_sim, vector))
    assert not obs.last_action_valid and obs.feedback.startswith("Last action is invalid.") and reason in obs.feedback
    assert obs.step == 1 and physics_digest(low_sim) == before


def test_reject_and_step_limit(low_sim):
    low_sim.reset("base", 2)
    obs = low_sim.reject("the action did not parse")
    assert obs.feedback == "Last action is invalid. the action did not parse" and obs.step == 1
    for _ in range(14):
        obs = low_sim.step(vector_action(low_sim, [45, 50, 40, 0, 60, 60, 1]))
    assert obs.done and not obs.success and obs.step == 15 and obs.feedback == "Last action was successful."
    assert low_sim.step(vector_action(low_sim, [45, 50, 40, 0, 60, 60, 1])).step == 15   # after done: no step


@pytest.mark.parametrize("family, subset, index", [("pick_and_place", "base", 3), ("stack", "complex", 4),
                                                   ("shape_sorter", "visual", 5), ("wipe", "common", 6),
                                                   ("pick_and_place", "spatial", 7)])
def test_expert_solves_a_sample_of_every_family(family, subset, index):
    from sim_node.low_level.sim import LowLevelSim
    sim = LowLevelSim(image_size=32, family=family)
    info, obs = sim.reset(subset, index)
    plan = sim.expert().plan
    assert all(p.startswith("[") and p.count(",") == 6 for p in plan)
    while not obs.done:
        obs = sim.step(sim.expert().action)
        assert obs.last_action_valid, obs.feedback
    assert obs.success and info.task_type == family and obs.step <= 15
    assert all(sim.sim_state().subgoals_satisfied)
    sim.close()


def test_families_and_references_differ_by_subset(low_sim):
    texts = {}
    for subset in ("base", "visual", "common", "spatial"):
        info, _ = low_sim.reset(subset, 0)
        texts[subset] = info.instruction
        assert info.task_type in FAMILIES
    assert len(set(texts.values())) == 4


def test_nan_and_skill_actions_are_refused(low_sim):
    from era_ros.contract.messages import KIND_SKILL, AgentAction
    low_sim.reset("base", 4)
    before = physics_digest(low_sim)
    nan = vector_action(low_sim, [float("nan"), 50, 30, 0, 60, 60, 1])
    assert "not a finite number" in low_sim.step(nan).feedback
    skill = AgentAction(low_sim.info.episode_id, 1, "[3, 'find a Apple']", kind=KIND_SKILL, skill_id=3)
    assert not low_sim.step(skill).last_action_valid
    assert physics_digest(low_sim) == before
