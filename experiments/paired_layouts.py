"""Did PPO change which layouts the greedy policy solves? Episode-by-episode pairs and the exact sign test.

A greedy evaluation replays the same layouts before and after PPO, so its outcomes pair up: an episode
either keeps its outcome, is gained or is lost. Fisher's exact test treats the two columns as independent
samples and spends its power on the layouts that both models solve or both fail. McNemar's exact test
reads only the changed pairs: with no effect a changed pair is a gain or a loss with even odds, so the
one-sided p is the chance of at least that many gains among them.

    .venv/bin/python experiments/paired_layouts.py RUN/high_seed4 RUN/high_seed5 [--split train] [--add 4:0]

Each folder is a `experiments/ppo_learning.py` cell: its epl_only/eval_SPLIT and epl_rl/eval_SPLIT hold the
episodes.jsonl of the two greedy evaluations. `--add GAINS:LOSSES` pools counts recorded for runs whose
episode logs are gone (say which in the report).
"""
from __future__ import annotations

import argparse
import json
from math import comb
from pathlib import Path


def outcomes(path: Path) -> dict[tuple[str, int], bool]:
    """Success per (subset, episode index) of one evaluation's episodes.jsonl."""
    lines = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {(r["subset"], r["index"]): bool(r["success"]) for r in lines}


def changed(before: dict, after: dict) -> tuple[list, list]:
    """The episodes gained and lost between two evaluations of the same layouts."""
    if before.keys() != after.keys():
        raise SystemExit(f"the evaluations do not replay the same episodes: {sorted(before.keys() ^ after.keys())}")
    gained = sorted(k for k in before if after[k] and not before[k])
    lost = sorted(k for k in before if before[k] and not after[k])
    return gained, lost


def sign_test(gains: int, losses: int) -> float:
    """One-sided exact p of at least `gains` gains among the changed pairs, each a gain with probability 1/2."""
    n = gains + losses
    return sum(comb(n, k) for k in range(gains, n + 1)) / 2 ** n


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("cells", nargs="+", help="ppo_learning.py cell folders (OUT/LEVEL_seedN)")
    p.add_argument("--split", default="train", help="train (the demonstrated episodes) or eval (held-out)")
    p.add_argument("--add", action="append", default=[], help="GAINS:LOSSES recorded for a run without logs")
    args = p.parse_args()
    gains = losses = 0
    for cell in map(Path, args.cells):
        before = outcomes(cell / "epl_only" / f"eval_{args.split}" / "episodes.jsonl")
        after = outcomes(cell / "epl_rl" / f"eval_{args.split}" / "episodes.jsonl")
        gained, lost = changed(before, after)
        gains, losses = gains + len(gained), losses + len(lost)
        print(f"{cell}: EPL-only {sum(before.values())}/{len(before)}, EPL+RL {sum(after.values())}/{len(after)}; "
              f"gained {[i for _, i in gained]}, lost {[i for _, i in lost]}")
    for counts in args.add:
        g, l = (int(x) for x in counts.split(":"))
        gains, losses = gains + g, losses + l
        print(f"added: gained {g}, lost {l}")
    print(f"pooled: {gains} gained, {losses} lost; one-sided exact sign test p = {sign_test(gains, losses):.4f}")


if __name__ == "__main__":
    main()
