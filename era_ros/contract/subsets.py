"""EmbodiedBench's five evaluation subsets and the episode seeds behind each (subset, index, split).

A seed is a hash of the episode's identity, never Python's ``hash`` (salted per process) nor a counter,
so the same (suite, subset, index, split) builds the same scene in every process, and the training
seeds can never coincide with an evaluation episode's.
"""
from __future__ import annotations

import hashlib
from collections.abc import Sequence

from era_ros.errors import InputError

SUBSETS = ("base", "complex", "visual", "common", "spatial")
SEEN_SUBSETS = ("base", "complex", "visual")
UNSEEN_SUBSETS = ("common", "spatial")
SPLITS = ("eval", "train")
EVAL_EPISODES = 50   # per subset, as in EmbodiedBench (50 per subset for EB-ALFRED)


def check(subset: str, index: int, split: str) -> None:
    """Raise ValueError on an episode that does not exist (the ROS layer turns it into a reset error)."""
    if subset not in SUBSETS:
        raise ValueError(f"unknown subset '{subset}' (one of {', '.join(SUBSETS)})")
    if split not in SPLITS:
        raise ValueError(f"unknown split '{split}' (eval or train)")
    if index < 0 or (split == "eval" and index >= EVAL_EPISODES):
        limit = f"0..{EVAL_EPISODES - 1}" if split == "eval" else ">= 0"
        raise ValueError(f"episode index {index} is out of range for split {split} ({limit})")


def check_episodes(subsets: Sequence[str], first_index: int, episodes: int, split: str) -> None:
    """Refuse, as the user's mistake (InputError), a request for episodes that do not exist: what a command
    checks before it starts a graph, where the simulator's own refusal would come only at the first reset."""
    if episodes < 1:
        raise InputError(f"episodes must be at least 1 (got {episodes})")
    if not subsets:
        raise InputError("no subsets given")
    try:
        for subset in subsets:
            check(subset, first_index, split)
            check(subset, first_index + episodes - 1, split)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def split_label(subset: str, split: str) -> str:
    """TaskInfo.split: 'seen' / 'unseen' for evaluation episodes (EmbodiedBench's split), else 'train'."""
    if split == "train":
        return "train"
    return "seen" if subset in SEEN_SUBSETS else "unseen"


def episode_seed(suite: str, subset: str, index: int, split: str, seed: int = 0) -> int:
    """Seed of one episode. The evaluation list is fixed, so ``seed`` only varies training episodes."""
    check(subset, index, split)
    key = f"{suite}/{subset}/{split}/{index}" + (f"/{seed}" if split == "train" else "")
    return int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little")


def episode_id(level: str, subset: str, index: int, split: str, seed: int = 0) -> str:
    return f"{level}-{subset}-{split}-{index}" + (f"-s{seed}" if split == "train" else "")
