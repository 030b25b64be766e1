"""`era eval`: success per subset of an agent, run as the agent node through the real graph.

The model under test is loaded by `era-agent-node` in its own process, exactly as it would be deployed;
the simulator and reward node run beside it, and the evaluation episodes are the fixed per-subset lists.
Results are per subset, with the seen (base, complex, visual), unseen (common, spatial) and 5-subset
averages where all of their subsets ran.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from era_ros.cli.report import add_report_command, report
from era_ros.contract.subsets import SEEN_SUBSETS, SUBSETS, UNSEEN_SUBSETS
from era_ros.graph.episode_client import subset_summary
from era_ros.graph.runner import running_graph

def evaluate(model: str, suite: str, subsets: list[str], episodes: int, image_size: int = 112,
             namespace: str = "/eval", max_new_tokens: int | None = None, first_index: int = 0, progress=print,
             workdir: str | Path | None = None, split: str = "eval") -> dict:
    """Run `episodes` episodes of each subset; model "" is the untrained embedded default. ``split="train"``
    replays the training episodes (the very layouts `era collect` recorded for EPL), which measures what
    the model learned from its demonstrations apart from how it generalises to new layouts."""
    # Unset values are left to the agent node's own defaults (the embedded model, its response limit).
    agent = {k: v for k, v in (("policy.model", model), ("sampling.max_new_tokens", max_new_tokens)) if v}
    nodes = [{"name": "sim_node", "executable": "era-sim-node", "parameters": {"suite": suite, "image_size": image_size}},
             {"name": "agent_node", "executable": "era-agent-node", "parameters": agent},
             {"name": "reward_node", "executable": "era-reward-node"}]
    start = time.monotonic()
    name = Path(model).name or "untrained"
    with running_graph(nodes, namespace, workdir=workdir) as client:
        results = client.run_episodes(subsets, episodes, split, first_index, on_episode=lambda r: progress(
            f"[eval] {name} {suite}/{r.subset}/{split}/{r.index}: success={r.success} steps={r.steps} "
            f"return={r.total_reward:+.1f} ({r.wall_s:.0f} s)"))
    per_subset = subset_summary(results)
    out = {"model": model or "untrained", "suite": suite, "split": split, "subsets": per_subset, "wall_s": time.monotonic() - start}
    return out | subset_averages(per_subset)


AVERAGES = {"seen": SEEN_SUBSETS, "unseen": UNSEEN_SUBSETS, "avg": SUBSETS}


def subset_averages(per_subset: dict[str, dict]) -> dict[str, float]:
    """The paper's seen, unseen and 5-subset ("Avg") success rates: each the plain mean over its subsets,
    and only where every one of them was evaluated, so a partial run is never read as the paper's column."""
    return {name: sum(per_subset[s]["success_rate"] for s in group) / len(group)
            for name, group in AVERAGES.items() if all(s in per_subset for s in group)}


def run(args) -> int:
    result = evaluate(args.model, args.suite, args.subsets, args.episodes, args.image_size,
                      max_new_tokens=args.max_new_tokens, first_index=args.first_index, split=args.split)
    rows = [[s, v["episodes"], v["success"], f"{v['success_rate']:.0%}", v["mean_return"]]
            for s, v in result["subsets"].items()]
    rows += [[f"({k} average)", "", "", f"{result[k]:.0%}", ""] for k in AVERAGES if k in result]
    report(f"Evaluation of {result['model']} ({args.suite} level, {args.split} episodes) through the graph, {result['wall_s']:.0f} s",
           ["subset", "episodes", "success", "rate", "mean return"], rows, result, args.json)
    if args.output:
        Path(args.output).write_text(json.dumps(result, indent=2) + "\n")
    return 0


def register(subparsers) -> None:
    p = add_report_command(subparsers, "eval", run, "success per subset of an agent model, through the ROS graph",
                           __doc__, "model, suite, split, wall_s, seen, unseen, avg, "
                           "subsets{name: {episodes, success, success_rate, mean_return}}.")
    p.add_argument("--model", default="", help="checkpoint folder (empty: the untrained embedded default)")
    p.add_argument("--suite", choices=["low", "high"], default="low", help="task level")
    p.add_argument("--subsets", nargs="+", default=list(SUBSETS), help="evaluation subsets")
    p.add_argument("--episodes", type=int, default=10, help="episodes per subset (the list has 50)")
    p.add_argument("--split", choices=["eval", "train"], default="eval",
                   help="episode list: the fixed evaluation episodes, or the training episodes EPL saw")
    p.add_argument("--first-index", type=int, default=0, help="first episode index of each subset")
    p.add_argument("--image-size", type=int, default=112, help="camera image side (match the model's training)")
    p.add_argument("--max-new-tokens", type=int, default=None,
                   help="agent response length limit (default: the agent node's; a cut-off response has no action)")
    p.add_argument("-o", "--output", help="also write the JSON result to this file")
