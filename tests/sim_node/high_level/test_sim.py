import pytest

from era_ros.contract.messages import HIGH
from sim_node.high_level.tasks import TASK_TYPES


def test_reset_contract(high_sim):
    info, obs = high_sim.reset("common", 3)
    assert info.level == HIGH and info.split == "unseen" and info.max_steps == 30 and info.skills
    assert obs.objects == [] and obs.image.shape == (48, 48, 3)
    names = [t for t in high_sim.scene.things]
    assert len(set(names)) == len(names)
    state = high_sim.sim_state()
    assert state.subgoals and len(state.subgoals) == len(state.subgoals_satisfied) and not state.success
    assert state.visual_description.startswith("The robot is at")


@pytest.mark.parametrize("task_type, subset, index", [(t, s, i) for i, (t, s) in enumerate(zip(
    TASK_TYPES, ("base", "complex", "visual", "common", "spatial", "complex", "base")))])
def test_expert_solves_a_sample_of_every_task_type(task_type, subset, index):
    from sim_node.high_level.sim import HighLevelSim
    sim = HighLevelSim(image_size=32, task_type=task_type)
    info, obs = sim.reset(subset, index)
    first = sim.expert()
    assert first.plan[0] == first.action.raw_text and len(first.plan) <= 30
    seen = [False] * len(sim.sim_state().subgoals)
    while not obs.done:
        obs = sim.step(sim.expert().action)
        assert obs.last_action_valid, obs.feedback
        seen = [a or b for a, b in zip(seen, sim.sim_state().subgoals_satisfied)]
    assert obs.success and all(seen) and info.task_type == task_type
    sim.close()


def test_expert_replans_after_a_deviation(high_sim):
    from tests.sim_node.helpers import skill_action
    high_sim.reset("base", 5)
    high_sim.step(skill_action(high_sim, "find a DeskLamp"))
    high_sim.step(skill_action(high_sim, "turn on the DeskLamp"))
    obs = None
    while obs is None or not obs.done:
        obs = high_sim.step(high_sim.expert().action)
    assert obs.success


def test_structurally_bad_actions_never_crash(high_sim):
    from era_ros.contract.messages import KIND_SKILL, KIND_VECTOR, AgentAction
    from tests.sim_node.helpers import physics_digest
    high_sim.reset("base", 1)
    before = physics_digest(high_sim)
    for action in (AgentAction("x", 0, "[999, 'fly']", kind=KIND_SKILL, skill_id=999, skill_name="fly"),
                   AgentAction("x", 0, "[0, 'open the Moon']", kind=KIND_SKILL, skill_id=0, skill_name="open the Moon"),
                   AgentAction("x", 0, "[1, 2, 3]", kind=KIND_VECTOR, vector=(1.0, 2.0, 3.0))):
        obs = high_sim.step(action)
        assert not obs.last_action_valid and obs.feedback.startswith("Last action is invalid.")
    assert physics_digest(high_sim) == before and high_sim.step_count == 3


def test_the_description_names_only_what_is_in_view(high_sim):
    """What lies in a closed receptacle is out of the camera's sight, so the description (the visual
    description of the trajectory-augmented thoughts) must not name it; once opened, it does."""
    hidden_then_shown = False
    for index in range(6):
        info, obs = high_sim.reset("base", index, "train")
        while not obs.done:
            s = high_sim.scene
            named = high_sim.describe().partition("It can reach ")[2].partition(".")[0].split(", ")
            enclosed = {t.name for t in s.things.values() if t.pickable and any(
                f.openable and not s.joint_is_open(f) and s.inside(t, f) for f in s.things.values())}
            assert not enclosed & set(named), high_sim.describe()
            hidden_before = enclosed & {t.name for t in s.things.values() if s.place_of(t) == s.robot_place}
            action = high_sim.expert().action
            obs = high_sim.step(action)
            if hidden_before and action.skill_name.startswith("open the"):
                hidden_then_shown |= bool(hidden_before & set(high_sim.describe().partition("It can reach ")[2]
                                                              .partition(".")[0].split(", ")))
    assert hidden_then_shown
