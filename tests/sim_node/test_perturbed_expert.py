"""The perturbed expert's mistakes are refused without touching the world, and it still succeeds where
the flawless expert does."""
import random

import pytest

from sim_node.cli import run_expert
from sim_node.perturbed_expert import refused_mistake
from sim_node.suites import make_simulator


@pytest.mark.parametrize("suite", ["low", "high"])
def test_mistakes_are_refused_and_the_expert_still_succeeds(suite):
    sim = make_simulator(suite, image_size=32)
    rng, mistakes, results = random.Random(0), 0, []
    try:
        for index in range(6):
            _, obs = sim.reset("base", index, "train")
            while not obs.done:
                expert = sim.expert()
                mistake = refused_mistake(sim, expert, rng) if rng.random() < 0.4 else None
                if mistake is None:
                    obs = sim.step(expert.action)
                    continue
                before = sim.sim_state()
                obs = sim.step(mistake)
                after = sim.sim_state()
                mistakes += 1
                assert not obs.last_action_valid and obs.feedback.startswith("Last action is invalid."), obs.feedback
                assert (after.objects_left_to_right, after.held_object, after.gripper_position, after.subgoals_satisfied) \
                    == (before.objects_left_to_right, before.held_object, before.gripper_position, before.subgoals_satisfied)
            results.append(obs.success)
        flawless = [run_expert(sim, "base", index, "train")[0] for index in range(6)]
    finally:
        sim.close()
    assert mistakes >= 4 and results == flawless
