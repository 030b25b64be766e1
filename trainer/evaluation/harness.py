"""The evaluation harness (`era eval`). Episodes of chosen subsets, spread over N graphs at once, scored per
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

import contextlib
import json
import os
import time
from pathlib import Path

from era_ros.bags.recording import expected_counts, recording, wait_for_recorder
from era_ros.errors import InputError
from era_ros.report import progress
from era_ros.contract.subsets import SEEN_SUBSETS, SUBSETS, UNSEEN_SUBSETS, check_episodes
from era_ros.graph.episode_client import EpisodeResult, run_spread, subset_summary
from era_ros.graph.node_list import environment_nodes
from era_ros.graph.runner import attached_graphs, running_graphs

ACTORS = ("agent", "expert")
AVERAGES = {"seen": SEEN_SUBSETS, "unseen": UNSEEN_SUBSETS, "avg": SUBSETS}


def evaluate(model: str, suite: str, subsets: list[str], episodes: int, image_size: int = 112,
             namespace: str = "/eval", max_new_tokens: int | None = None, first_index: int = 0, progress=progress,
             workdir: str | Path | None = None, split: str = "eval", namespaces: int = 1, actor: str = "agent",
             agent_params: dict | None = None, out: str | Path | None = None, gif: int = 0,
             attach: list[str] | None = None, record: str | Path | None = None) -> dict:
    """Run `episodes` episodes of each subset over `namespaces` graphs; model "" is the untrained embedded
    default. ``split="train"`` replays the training episodes (the layouts `era collect` recorded for EPL),
    which measures what the model learned from its demonstrations apart from how it generalises.
    ``agent_params`` are further agent node parameters (``{"sampling.temperature": 1.0}``). ``attach``
    names graphs already running, here or on other hosts, to drive instead of starting any: their actor
    and model are whatever they were started with (``model`` then only names them in the report).
    ``record`` is a folder for one bag per namespace (RECORD/eval0, ...), EPL-ready and replayable; a
    recorder that dies stops the evaluation (era_ros.bags.recording)."""
    if actor not in ACTORS:
        raise InputError(f"unknown actor '{actor}' (choose from {', '.join(ACTORS)})")
    if namespaces < 1:
        raise InputError(f"namespaces must be at least 1 (got {namespaces})")
    check_episodes(subsets, first_index, episodes, split)
    if model and actor == "agent" and not attach:   # a broken folder is named now, not by a node's log
        from agent_node.hf_backend import check_checkpoint

        check_checkpoint(model)
    # Unset values are left to the agent node's own defaults (the embedded model, its response limit).
    agent = {k: v for k, v in (("policy.model", model), ("sampling.max_new_tokens", max_new_tokens)) if v}
    agent |= agent_params or {}
    nodes = environment_nodes(suite, image_size, actor, agent_params=agent)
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
            from trainer.evaluation.episode_gif import write_episode_gif
            write_episode_gif(r, out / "gifs" / f"{r.subset}_{r.index}.gif")
        r.frames = []   # kept for the GIF alone

    names = [f"{namespace}{i}" for i in range(namespaces)] if namespaces > 1 else [namespace]
    graphs = attached_graphs(attach) if attach else running_graphs(nodes, names, workdir=workdir, env=threads)
    with graphs as clients, contextlib.ExitStack() as recorders:
        recs = {}
        for client in clients if record else []:
            recs[client.namespace] = rec = recorders.enter_context(
                recording(Path(record) / client.namespace.strip("/"), client.namespace))
            client.watchers.append(rec.check)
        for client in clients if record else []:
            wait_for_recorder(client, recs[client.namespace])
        started = time.monotonic()
        results = run_spread(clients, subsets, episodes, split, first_index, on_episode,
                             with_stats=actor == "agent", keep_frames=bool(out and gif))
        episodes_s = time.monotonic() - started
        if record:
            time.sleep(1.0)   # the last rewards reach the recorders too
    for ns, rec in recs.items():
        rec.check_counts(expected_counts([(r.steps, True) for rs in results.values() for r in rs if r.namespace == ns]))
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
