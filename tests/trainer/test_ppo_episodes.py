"""Which training episodes each PPO iteration plays (fresh blocks, or a fixed training set cycled), and the
per-episode log of what each one earned."""
import json

import pytest

from era_ros.cli.errors import InputError
from trainer.data_parallel import Processes
from trainer.ppo import PPOConfig, append_episodes, episode_specs, train, varied_layouts
from trainer.rollout import EpisodeRecord, TurnRecord

ONE = Processes(rank=0, world=1, device="cpu", use_cuda=False)


def indices(cfg: PPOConfig, iterations: int, procs: Processes = ONE) -> list[list[int]]:
    return [[s.index for s in episode_specs(cfg, k, procs)] for k in range(iterations)]


def test_every_iteration_takes_fresh_episodes_by_default():
    assert indices(PPOConfig(envs=2, first_index=5), 3) == [[5, 6], [7, 8], [9, 10]]


def test_a_training_set_is_cycled_from_its_first_index():
    cfg = PPOConfig(envs=2, episodes_per_iteration=4, first_index=5, train_episodes=6)
    assert indices(cfg, 3) == [[5, 6, 7, 8], [9, 10, 5, 6], [7, 8, 9, 10]]


def test_processes_split_each_block_and_together_play_all_of_it():
    cfg = PPOConfig(envs=1, train_episodes=3)
    ranks = [indices(cfg, 2, Processes(rank=r, world=2, device="cpu", use_cuda=False)) for r in (0, 1)]
    assert ranks == [[[0], [2]], [[1], [0]]]


def test_subsets_alternate_along_the_block():
    specs = episode_specs(PPOConfig(envs=4, subsets=("base", "spatial")), 0, ONE)
    assert [(s.subset, s.index) for s in specs] == [("base", 0), ("spatial", 1), ("base", 2), ("spatial", 3)]


def played(index: int, rewards: list[tuple[float, float, float]], success: bool) -> EpisodeRecord:
    turns = [TurnRecord(None, [1], [0.0], "", parse_ok=i > 0, reward=sum(r), reward_terms=r)
             for i, r in enumerate(rewards)]
    return EpisodeRecord("/ppo0", f"low-base-train-{index}", "base", index, "train", 0, success=success, turns=turns)


def test_each_rollout_episode_is_a_line_and_a_resumed_iteration_replaces_its_lines(tmp_path):
    log = tmp_path / "episodes.jsonl"
    first = [played(3, [(0.0, 1.0, -0.5), (1.0, 0.0, 0.0)], True), played(4, [(0.0, 0.0, -0.5)], False)]
    append_episodes(log, 0, first)
    append_episodes(log, 1, [played(5, [(0.0, 1.0, 0.0)], False)])
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert [(x["iteration"], x["index"], x["success"], x["turns"], x["parsed_turns"]) for x in lines] == \
        [(0, 3, True, 2, 1), (0, 4, False, 1, 0), (1, 5, False, 1, 0)]
    assert lines[0]["return"] == 1.5 and lines[0]["reward_terms"] == [1.0, 1.0, -0.5]
    append_episodes(log, 1, [played(6, [(0.0, 0.0, 0.0)], False)])   # iteration 1 again, after a resume
    assert [json.loads(line)["index"] for line in log.read_text().splitlines()] == [3, 4, 6]


def test_a_layout_varies_when_its_episodes_earned_different_task_returns():
    """Success and subgoal terms count, the behaviour term does not, and a layout played once is settled."""
    episodes = [played(0, [(0.0, 1.0, -0.5), (1.0, 0.0, 0.0)], True), played(0, [(0.0, 1.0, 0.0)], False),
                played(1, [(0.0, 0.0, -0.5)], False), played(1, [(0.0, 0.0, 0.0)], False),
                played(2, [(1.0, 0.0, 0.0)], True)]
    assert varied_layouts(episodes, ONE) == {("base", 0)}


@pytest.mark.parametrize("train_episodes, per_iteration", [(0, 8), (8, 8)])
def test_drop_settled_is_refused_when_no_layout_is_played_twice(tmp_path, train_episodes, per_iteration):
    cfg = PPOConfig(model=str(tmp_path / "none"), out=str(tmp_path / "run"), drop_settled=True,
                    train_episodes=train_episodes, episodes_per_iteration=per_iteration)
    with pytest.raises(InputError, match="--drop-settled"):
        train(cfg)
    assert not (tmp_path / "run").exists()
