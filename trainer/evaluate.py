"""`era eval`: the evaluation harness. Episodes of chosen subsets, spread over N graphs at once, scored per
subset the way the paper's tables are.

Each graph is a namespace of its own (sim node, actor, reward node, one process each), so the model under
test is loaded by `era-agent-node` exactly as it would be deployed. The actor is that agent node (a
checkpoint, or the untrained embedded default) or the simulator's scripted expert. Per subset: success
rate, task progress (fraction of subgoals reached), mean steps, the share of refused and of unparsable
turns, and the agent's input tokens per turn; then the seen (base, complex, visual), unseen (common,
spatial) and 5-subset averages where all of their subsets ran. With `--out DIR`: result.json, table.md
(the seed's main-table layout), episodes.jsonl (one line per episode) and, with `--gif N`, a GIF of the
first N episodes of each subset with the agent's action and thought under each frame.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import yaml

from era_ros.cli.errors import InputError
from era_ros.cli.report import add_report_command, report
from era_ros.contract.subsets import SEEN_SUBSETS, SUBSETS, UNSEEN_SUBSETS
from era_ros.graph.episode_client import EpisodeResult, run_spread, subset_summary
from era_ros.graph.runner import attached_graphs, running_graphs

ACTORS = ("agent", "expert")
AVERAGES = {"seen": SEEN_SUBSETS, "unseen": UNSEEN_SUBSETS, "avg": SUBSETS}


def graph_nodes(actor: str, suite: str, image_size: int, agent_params: dict) -> list[dict]:
    """One namespace's nodes: the expert lives inside the simulator's process (it reads the sim state)."""
    sim = {"suite": suite, "image_size": image_size}
    if actor == "expert":
        return [{"name": "sim_node", "executable": "era-expert-node", "parameters": sim},
                {"name": "reward_node", "executable": "era-reward-node"}]
    return [{"name": "sim_node", "executable": "era-sim-node", "parameters": sim},
            {"name": "agent_node", "executable": "era-agent-node", "parameters": agent_params},
            {"name": "reward_node", "executable": "era-reward-node"}]


def evaluate(model: str, suite: str, subsets: list[str], episodes: int, image_size: int = 112,
             namespace: str = "/eval", max_new_tokens: int | None = None, first_index: int = 0, progress=print,
             workdir: str | Path | None = None, split: str = "eval", namespaces: int = 1, actor: str = "agent",
             agent_params: dict | None = None, out: str | Path | None = None, gif: int = 0,
             attach: list[str] | None = None) -> dict:
    """Run `episodes` episodes of each subset over `namespaces` graphs; model "" is the untrained embedded
    default. ``split="train"`` replays the training episodes (the layouts `era collect` recorded for EPL),
    which measures what the model learned from its demonstrations apart from how it generalises.
    ``agent_params`` are further agent node parameters (``{"sampling.temperature": 1.0}``). ``attach``
    names graphs already running, here or on other hosts, to drive instead of starting any: their actor
    and model are whatever they were started with (``model`` then only names them in the report)."""
    if actor not in ACTORS:
        raise InputError(f"unknown actor '{actor}' (choose from {', '.join(ACTORS)})")
    if namespaces < 1 or episodes < 1:
        raise InputError(f"namespaces and episodes must be at least 1 (got {namespaces} and {episodes})")
    # Unset values are left to the agent node's own defaults (the embedded model, its response limit).
    agent = {k: v for k, v in (("policy.model", model), ("sampling.max_new_tokens", max_new_tokens)) if v}
    agent |= agent_params or {}
    nodes = graph_nodes(actor, suite, image_size, agent)
    # The cores shared out among the graphs' models: oversubscribed torch threads slow every one of them.
    threads = {"OMP_NUM_THREADS": str(max(1, len(os.sched_getaffinity(0)) // namespaces))}
    label = "expert" if actor == "expert" else model or ("attached " + " ".join(attach) if attach else "untrained")
    name = Path(label).name if model else label
    out = Path(out) if out else None
    start = time.monotonic()

    def on_episode(r: EpisodeResult) -> None:
        progress(f"[eval] {name} {suite}/{r.subset}/{split}/{r.index}: success={r.success} steps={r.steps} "
                 f"progress={r.progress:.0%} return={r.total_reward:+.1f} ({r.wall_s:.0f} s)")
        if out and gif and r.index < first_index + gif:
            from trainer.episode_gif import write_episode_gif
            write_episode_gif(r, out / "gifs" / f"{r.subset}_{r.index}.gif")
        r.frames = []   # kept for the GIF alone

    names = [f"{namespace}{i}" for i in range(namespaces)] if namespaces > 1 else [namespace]
    graphs = attached_graphs(attach) if attach else running_graphs(nodes, names, workdir=workdir, env=threads)
    with graphs as clients:
        started = time.monotonic()
        results = run_spread(clients, subsets, episodes, split, first_index, on_episode,
                             with_stats=actor == "agent", keep_frames=bool(out and gif))
        episodes_s = time.monotonic() - started
    per_subset = subset_summary(results)
    turns = sum(r.steps for rs in results.values() for r in rs)
    result = {"model": label, "suite": suite, "split": split,
              "namespaces": len(clients), "subsets": per_subset, "turns": turns,
              "turns_per_s": turns / episodes_s if episodes_s > 0 else 0.0,
              "wall_s": time.monotonic() - start} | subset_averages(per_subset)
    if out:
        write_outputs(out, result, results)
    return result


def subset_averages(per_subset: dict[str, dict]) -> dict[str, float]:
    """The paper's seen, unseen and 5-subset ("Avg") success rates: each the plain mean over its subsets,
    and only where every one of them was evaluated, so a partial run is never read as the paper's column."""
    return {name: sum(per_subset[s]["success_rate"] for s in group) / len(group)
            for name, group in AVERAGES.items() if all(s in per_subset for s in group)}


def main_table(rows: dict[str, dict]) -> str:
    """Markdown in the seed's main-table layout: one row per model, Avg then the five subsets (success %),
    a column left empty where that subset was not run."""
    head = "| model | Avg | Base | Complex | Visual | Common | Spatial |\n|---|---|---|---|---|---|---|\n"

    def cell(value) -> str:
        return "" if value is None else f"{100 * value:.1f}"

    return head + "".join(
        f"| {name} | {cell(r.get('avg'))} | " + " | ".join(cell(r["subsets"].get(s, {}).get("success_rate"))
                                                          for s in SUBSETS) + " |\n" for name, r in rows.items())


def write_outputs(out: Path, result: dict, results: dict[str, list[EpisodeResult]]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    (out / "table.md").write_text(main_table({result["model"]: result}))
    with open(out / "episodes.jsonl", "w") as f:
        for rs in results.values():
            for r in rs:
                f.write(json.dumps(r.record()) + "\n")


def percent(value, missing: str = "n/a") -> str:
    return missing if value is None else f"{value:.0%}"


def agent_parameters(pairs: list[str]) -> dict:
    """`-p NAME:=VALUE` pairs, each value read as YAML as `ros2 run` reads it (1.0 a float, none a string)."""
    params = {}
    for pair in pairs:
        name, sep, value = pair.partition(":=")
        if not sep or not name:
            raise InputError(f"-p {pair!r}: expected NAME:=VALUE (e.g. sampling.temperature:=0.7)")
        params[name] = yaml.safe_load(value)
    return params


def run(args) -> int:
    params = agent_parameters(args.param)
    result = evaluate(args.model, args.suite, args.subsets, args.episodes, args.image_size,
                      max_new_tokens=args.max_new_tokens, first_index=args.first_index, split=args.split,
                      namespaces=args.namespaces, actor=args.actor, agent_params=params, out=args.out, gif=args.gif,
                      attach=args.attach)
    rows = [[s, v["episodes"], v["success"], percent(v["success_rate"]), percent(v["progress"]),
             f"{v['mean_steps']:.1f}", percent(v["invalid_rate"]), percent(v["unparsable_rate"]),
             "n/a" if v["input_tokens"] is None else f"{v['input_tokens']:.0f}", f"{v['mean_return']:+.1f}"]
            for s, v in result["subsets"].items()]
    rows += [[f"({k} average)", "", "", percent(result[k])] + [""] * 6 for k in AVERAGES if k in result]
    report(f"Evaluation of {result['model']} ({args.suite} level, {args.split} episodes) over {result['namespaces']} "
           f"graph(s): {result['turns']} turns at {result['turns_per_s']:.2f} turns/s, {result['wall_s']:.0f} s in all",
           ["subset", "episodes", "success", "rate", "progress", "steps", "refused", "unparsable", "input tok",
            "return"], rows, result, args.json)
    return 0


def register(subparsers) -> None:
    p = add_report_command(subparsers, "eval", run, "the evaluation harness: success per subset, over N graphs",
                           __doc__, "model, suite, split, namespaces, turns, turns_per_s, wall_s, seen, unseen, avg, "
                           "subsets{name: {episodes, success, success_rate, progress, mean_steps, invalid_rate, "
                           "unparsable_rate, input_tokens, mean_return}}.")
    p.add_argument("--model", default="", help="checkpoint folder (empty: the untrained embedded default)")
    p.add_argument("--actor", choices=ACTORS, default="agent",
                   help="who acts: the agent node running --model, or the simulator's scripted expert")
    p.add_argument("--suite", choices=["low", "high"], default="low", help="task level")
    p.add_argument("--subsets", nargs="+", default=list(SUBSETS), help="evaluation subsets")
    p.add_argument("--episodes", type=int, default=10, help="episodes per subset (the list has 50)")
    p.add_argument("--namespaces", type=int, default=1,
                   help="graphs run side by side (/eval0, /eval1, ...), episodes shared out among them; "
                        "the CPU threads are divided among their models")
    p.add_argument("--attach", nargs="+", metavar="NAMESPACE",
                   help="drive graphs already running (each a driver, an actor and a reward node, on this host or "
                        "another of the same ROS_DOMAIN_ID) instead of starting any; --actor says what acts there")
    p.add_argument("--split", choices=["eval", "train"], default="eval",
                   help="episode list: the fixed evaluation episodes, or the training episodes EPL saw")
    p.add_argument("--first-index", type=int, default=0, help="first episode index of each subset")
    p.add_argument("--image-size", type=int, default=112, help="camera image side (match the model's training)")
    p.add_argument("--max-new-tokens", type=int, default=None,
                   help="agent response length limit (default: the agent node's; a cut-off response has no action)")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="a further agent node parameter, as `ros2 run` takes it (-p sampling.temperature:=0.7)")
    p.add_argument("--out", help="folder for result.json, table.md, episodes.jsonl and the GIFs")
    p.add_argument("--gif", type=int, default=0, help="with --out: GIFs of the first N episodes of each subset")
