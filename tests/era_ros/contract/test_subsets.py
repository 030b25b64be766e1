"""Episode seeds and subsets: stable across processes, train and eval apart, bad episodes refused."""
import pytest

from era_ros.contract import subsets


def test_episode_seeds_are_stable_and_split_apart():
    a = subsets.episode_seed("s", "base", 3, "eval")
    assert a == subsets.episode_seed("s", "base", 3, "eval", seed=7)        # eval ignores the seed
    assert a != subsets.episode_seed("s", "base", 3, "train")
    assert subsets.episode_seed("s", "base", 3, "train", 1) != subsets.episode_seed("s", "base", 3, "train", 2)
    seeds = {subsets.episode_seed("s", sub, i, "eval") for sub in subsets.SUBSETS for i in range(50)}
    assert len(seeds) == 250


def test_split_labels_and_bounds():
    assert [subsets.split_label(s, "eval") for s in subsets.SUBSETS] == ["seen"] * 3 + ["unseen"] * 2
    assert subsets.split_label("common", "train") == "train"
    with pytest.raises(ValueError):
        subsets.check("base", subsets.EVAL_EPISODES, "eval")
    with pytest.raises(ValueError):
        subsets.check("nope", 0, "eval")
    subsets.check("base", 10_000, "train")
