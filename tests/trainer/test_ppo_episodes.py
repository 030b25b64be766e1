"""Which training episodes each PPO iteration plays: fresh blocks, or a fixed training set cycled."""
from trainer.data_parallel import Processes
from trainer.ppo import PPOConfig, episode_specs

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
