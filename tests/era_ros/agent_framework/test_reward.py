"""Hand-computed episodes of both levels against the seed's reward table (success 4/3, subgoal +1,
behaviour -0.5 invalid / +-0.5 on q_t), with every step's arithmetic written next to its state."""
from dataclasses import replace

import pytest

from era_ros.contract.messages import HIGH, LOW, AgentAction, ObjectState, SimState
from era_ros.agent_framework.reward import RewardConfig, RewardTracker

SUBGOALS = ["Spoon in Plate", "Plate on DiningTable", "Plate is clean"]


def high_state(step, satisfied, valid=True, success=False):
    return SimState("ep-h", step, HIGH, subgoals=SUBGOALS, subgoals_satisfied=list(satisfied),
                    last_action_valid=valid, success=success, done=success)


def action(step, parse_ok=True, description=""):
    return AgentAction("ep", step, raw_text="...", parse_ok=parse_ok,
                       parse_error="" if parse_ok else "missing_action: no <|action_start|>",
                       visual_description=description)


F, T = False, True
# (action, state after it, r_success, r_subgoal, r_behavior)
HIGH_EPISODE = [
    (action(0), high_state(1, [T, F, F]), 0, 1, 0),                       # subgoal 0 is new: +1
    (action(1), high_state(2, [T, F, F], valid=False), 0, 0, -0.5),       # env rejects the action: -0.5
    (action(2, parse_ok=False), high_state(3, [T, F, F], valid=False), 0, 0, -0.5),  # unparsable: -0.5 once
    (action(3), high_state(4, [F, T, F]), 0, 1, 0),                       # 0 lost, 1 new: +1
    (action(4), high_state(5, [T, T, F]), 0, 0, 0),                       # 0 again is not new: 0
    (action(5), high_state(6, [T, T, T], success=True), 4, 1, 0),         # 2 new +1, success +4
]


def play(tracker, initial, episode):
    prev, rewards = initial, []
    for act, cur, *_ in episode:
        rewards.append(tracker.step(prev, cur, act))
        prev = cur
    return rewards


def test_high_level_episode_matches_the_hand_computation():
    tracker = RewardTracker()
    tracker.reset(high_state(0, [F, F, F]))
    rewards = play(tracker, high_state(0, [F, F, F]), HIGH_EPISODE)
    assert [(r.success, r.subgoal, r.behavior) for r in rewards] == [tuple(row[2:]) for row in HIGH_EPISODE]
    assert [r.total for r in rewards] == [1, -0.5, -0.5, 1, 0, 5]
    assert sum(r.total for r in rewards) == 6
    assert [r.step for r in rewards] == [0, 1, 2, 3, 4, 5]
    assert [r.done for r in rewards] == [F, F, F, F, F, T]
    assert "unusable output: missing_action" in rewards[2].detail
    assert "'Plate is clean'" in rewards[5].detail and "success +4" in rewards[5].detail


@pytest.mark.parametrize("config, totals", [
    (RewardConfig(use_subgoal=False, use_behavior=False), [0, 0, 0, 0, 0, 4]),   # sparse success only
    (RewardConfig(use_behavior=False), [1, 0, 0, 1, 0, 5]),                      # success + subgoal
    (RewardConfig(use_success=False, use_subgoal=False), [0, -0.5, -0.5, 0, 0, 0]),
])
def test_components_switch_off_for_the_reward_ablation(config, totals):
    tracker = RewardTracker(config)
    tracker.reset(high_state(0, [F, F, F]))
    assert [r.total for r in play(tracker, high_state(0, [F, F, F]), HIGH_EPISODE)] == totals


@pytest.mark.parametrize("training_step, totals", [(99, [1, -0.5, -0.5, 1, 0, 5]), (100, [0, 0, 0, 0, 0, 4])])
def test_shaping_stops_after_n_training_steps(training_step, totals):
    tracker = RewardTracker(RewardConfig(shaping_steps=100))
    tracker.reset(high_state(0, [F, F, F]), training_step=training_step)
    rewards = play(tracker, high_state(0, [F, F, F]), HIGH_EPISODE)
    assert [r.total for r in rewards] == totals


def test_subgoals_true_at_the_start_earn_nothing():
    tracker = RewardTracker()
    tracker.reset(high_state(0, [T, F, F]))
    assert tracker.step(high_state(0, [T, F, F]), high_state(1, [T, T, F]), action(0)).subgoal == 1


# Low level: four objects left to right; the star and the red container are the task's targets.
OBJECTS = [ObjectState("star", "star", "red", position=(0.05, -0.30, 0.62)),
           ObjectState("cube", "cube", "teal", position=(0.27, -0.05, 0.62)),
           ObjectState("container_purple", "container", "purple", position=(0.45, 0.05, 0.62)),
           ObjectState("container_red", "container", "red", position=(0.50, 0.30, 0.62))]
CORRECT = ("From left to right, I can see a red star at [35, 20, 2], a teal cube at [57, 45, 2], "
           "a purple container at [75, 55, 2], and a red container at [80, 80, 2].")


def low_state(step, gripper, success=False):
    return SimState("ep-l", step, LOW, gripper_position=gripper, target_objects=["star", "container_red"],
                    objects_left_to_right=OBJECTS, success=success, done=success)


LOW_EPISODE = [
    # |gripper - star| = 0.18 <= 0.2: +1; description all 4 right, q = 1 > 0.75: +0.5
    (action(0, description=CORRECT), low_state(1, (0.05, -0.30, 0.80)), 0, 1, 0.5),
    # still near the star (already counted): 0; no description, q = 0 < 0.25: -0.5
    (action(1), low_state(2, (0.05, -0.30, 0.64)), 0, 0, -0.5),
    # no gripper pose: no subgoal term; 3 of 4 right, q = 0.75 is not > 0.75: 0
    (action(2, description=CORRECT.replace("a red container", "a blue container")), low_state(3, None), 0, 0, 0),
    # |gripper - red container| = 0.13: +1; only the star right, q = 0.25 is not < 0.25: 0
    (action(3, description="a red star, a red cube, a red container and a blue container"),
     low_state(4, (0.50, 0.30, 0.75)), 0, 1, 0),
    # the action part is unusable but the thought's description is right: q = 1 still earns +0.5; success: +3
    (action(4, parse_ok=False, description=CORRECT), low_state(5, (0.50, 0.30, 0.70), success=True), 3, 0, 0.5),
]


def test_low_level_episode_matches_the_hand_computation():
    tracker = RewardTracker()
    initial = low_state(0, (0.30, 0.00, 1.20))
    tracker.reset(initial)
    rewards = play(tracker, initial, LOW_EPISODE)
    assert [(r.success, r.subgoal, r.behavior) for r in rewards] == [tuple(row[2:]) for row in LOW_EPISODE]
    assert [r.total for r in rewards] == [1.5, -0.5, 0, 1, 3.5]
    assert "no gripper pose" in rewards[2].detail
    assert "q_t = 0.75" in rewards[2].detail and "q_t = 0.25" in rewards[3].detail


def test_two_targets_reached_in_one_turn_pay_one_now_and_one_next_turn():
    """The paper's pseudocode marks the first newly approached target and returns: at most +1 a turn."""
    near_both = [replace(o, position=(0.1, 0.0, 0.7)) for o in OBJECTS]
    tracker = RewardTracker(RewardConfig(use_behavior=False))
    initial = low_state(0, (0.3, 0.0, 1.2))
    tracker.reset(initial)
    there = replace(low_state(1, (0.1, 0.0, 0.75)), objects_left_to_right=near_both)
    first = tracker.step(initial, there, action(0))
    second = tracker.step(there, replace(there, step=2), action(1))
    third = tracker.step(there, replace(there, step=3), action(2))
    assert (first.subgoal, second.subgoal, third.subgoal) == (1, 1, 0)
    assert "approached: star" in first.detail and "approached: container_red" in second.detail


def test_grounding_is_judged_against_the_observed_state():
    # The description matches the scene the agent saw (prev), not the one after its action.
    swapped = [OBJECTS[1], OBJECTS[0], OBJECTS[2], OBJECTS[3]]
    tracker = RewardTracker(RewardConfig(use_subgoal=False))
    initial = low_state(0, (0.3, 0.0, 1.2))
    tracker.reset(initial)
    after = replace(low_state(1, (0.3, 0.0, 1.2)), objects_left_to_right=swapped)
    assert tracker.step(initial, after, action(0, description=CORRECT)).behavior == 0.5


def test_missing_ground_truth_degrades_to_no_behavior_term():
    tracker = RewardTracker()
    blind = replace(low_state(0, (0.3, 0.0, 1.2)), objects_left_to_right=[replace(OBJECTS[0], color="")])
    tracker.reset(blind)
    reward = tracker.step(blind, blind, action(0))
    assert reward.behavior == 0 and "lacks a type or colour" in reward.detail
    assert "target 'container_red' not among the reported objects" in reward.detail


def test_a_driver_without_subgoals_or_targets_loses_only_that_term():
    tracker = RewardTracker()
    bare = SimState("ep", 0, HIGH)
    tracker.reset(bare)
    reward = tracker.step(bare, replace(bare, last_action_valid=False), action(0))
    assert (reward.subgoal, reward.behavior) == (0, -0.5) and "no subgoals from the driver" in reward.detail
    no_targets = replace(low_state(0, (0.05, -0.30, 0.62)), target_objects=[])
    tracker.reset(no_targets)
    reward = tracker.step(no_targets, no_targets, action(0, description=CORRECT))
    assert (reward.subgoal, reward.behavior) == (0, 0.5) and "no target objects" in reward.detail
