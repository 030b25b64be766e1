"""`era bench rollout`: PPO rollout throughput over the ROS graph, and what the graph costs per turn.

Part 1 plays the same kind of episodes with 1, 2 and 4 environment namespaces (a sim node and a reward node
each, in their own processes) and the policy in this process, as `era train ppo` does: the turns of all
waiting environments are generated as one batch, so turns/s should grow with the namespaces.

Part 2 asks what the graph adds to a turn. The 1-namespace episodes are replayed in process by
`era bench sim --replay` (a child process: nothing here imports the simulator) with the very actions the
policy took: the same action checks, steps, sim states and rewards, no DDS. The model's part of a turn
is the same in both by construction, so it is measured once (the generate_batch calls, preprocessing
included) and added to the replay's time. The ratio is graph time per turn over in-process time per turn.
"""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from era_ros.report import add_report_command, at_least, report

JSON_KEYS = ("model, suite, max_new_tokens, runs[{envs, episodes, turns, wall_s, model_s, turns_per_s}], "
             "speedup_max_vs_1, in_process{turns, graph_s_per_turn, in_process_s_per_turn, ratio, "
             "graph_outside_share, in_process_outside_share, same_outcomes}.")


class TimedPolicy:
    """The policy with a stopwatch on its batched generate (tokenization and image processing included)."""

    def __init__(self, policy):
        self.policy, self.seconds = policy, 0.0

    def generate_batch(self, prompts, options):
        start = time.perf_counter()
        try:
            return self.policy.generate_batch(prompts, options)
        finally:
            self.seconds += time.perf_counter() - start


def play(policy: TimedPolicy, nodes: list[dict], envs: int, episodes_per_env: int, sampling, workdir: Path):
    """Episodes base/0.. over `envs` namespaces; the graphs' start-up is not timed, only the episodes."""
    from trainer.rl.rollout import EpisodeSpec, collect, environments

    namespaces = [f"/bench_rollout{envs}_{i}" for i in range(envs)]
    specs = [EpisodeSpec("base", i, "train", 0) for i in range(envs * episodes_per_env)]
    with environments(nodes, namespaces, workdir=workdir) as seats:
        policy.seconds = 0.0
        start = time.monotonic()
        records = collect(policy, seats, specs, sampling)
        wall = time.monotonic() - start
    turns = sum(len(r.turns) for r in records)
    row = {"envs": envs, "episodes": len(records), "turns": turns, "wall_s": wall, "model_s": policy.seconds,
           "turns_per_s": turns / wall}
    return row, records


def replay_in_process(records, suite: str, image_size: int, workdir: Path) -> dict:
    spec = {"suite": suite, "image_size": image_size, "episodes": [
        {"subset": r.subset, "index": r.index, "split": r.split, "seed": r.seed,
         "actions": [dataclasses.asdict(t.action) for t in r.turns]} for r in records]}
    path = workdir / "replay.json"
    path.write_text(json.dumps(spec))
    out = subprocess.run([sys.executable, "-m", "era_ros.cli", "bench", "sim", "--replay", str(path), "--json"],
                         capture_output=True, text=True, timeout=600)
    if out.returncode != 0:
        raise RuntimeError(f"era bench sim --replay failed (exit {out.returncode}):\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(args) -> int:
    from transformers.utils.logging import disable_progress_bar

    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.policy import SamplingOptions
    from agent_node.default_model import default_model_dir
    from era_ros.graph.node_list import environment_nodes

    disable_progress_bar()
    work = Path(tempfile.mkdtemp(prefix="era-bench-rollout-"))
    model = args.model or str(default_model_dir(args.size, args.image_size))
    policy = TimedPolicy(HFPolicy(HFPolicyConfig(model=model)))
    sampling = SamplingOptions(max_new_tokens=args.max_new_tokens, temperature=args.temperature, seed=args.seed)
    nodes = environment_nodes(args.suite, args.image_size, "caller")
    runs, first_records = [], None
    for envs in args.envs:
        row, records = play(policy, nodes, envs, args.episodes_per_env, sampling, work / f"graphs{envs}")
        runs.append(row)
        print(f"[bench rollout] {envs} namespace(s): {row['turns']} turns in {row['wall_s']:.1f} s "
              f"= {row['turns_per_s']:.2f} turns/s", flush=True)
        if envs == 1:
            first_records, one = records, row
    data = {"model": args.model or f"tiny {args.size} (untrained)", "suite": args.suite,
            "max_new_tokens": args.max_new_tokens, "runs": runs}
    base = next((r for r in runs if r["envs"] == 1), None)
    if base:
        data["speedup_max_vs_1"] = runs[-1]["turns_per_s"] / base["turns_per_s"]
    rows = [[r["envs"], r["episodes"], r["turns"], r["wall_s"], r["model_s"], r["turns_per_s"],
             r["turns_per_s"] / base["turns_per_s"] if base else float("nan")] for r in runs]
    title = f"Rollout throughput ({data['model']}, {args.suite}, up to {args.max_new_tokens} new tokens per turn)"
    if first_records:
        replayed = replay_in_process(first_records, args.suite, args.image_size, work)
        graph = one["wall_s"] / one["turns"]
        in_process = (one["model_s"] + replayed["seconds"]) / one["turns"]
        same = [(r.success, len(r.turns)) for r in first_records] == [
            (e["success"], e["steps"]) for e in replayed["episodes"]]
        data["in_process"] = {"turns": one["turns"], "graph_s_per_turn": graph, "in_process_s_per_turn": in_process,
                              "ratio": graph / in_process, "graph_outside_share": 1 - one["model_s"] / one["wall_s"],
                              "in_process_outside_share": replayed["seconds"] / (one["model_s"] + replayed["seconds"]),
                              "same_outcomes": same}
        title += (f"\n1 namespace vs in process, same {one['turns']} turns: {graph * 1000:.0f} ms vs "
                  f"{in_process * 1000:.0f} ms per turn = {graph / in_process:.3f}x; outside the model "
                  f"{100 * data['in_process']['graph_outside_share']:.1f} % vs "
                  f"{100 * data['in_process']['in_process_outside_share']:.1f} % of a turn"
                  + ("" if same else " (WARNING: the replay's outcomes differ from the graph's)"))
    report(title, ["envs", "episodes", "turns", "wall s", "model s", "turns/s", "vs 1"], rows, data, args.json)
    return 0


def register(subparsers) -> None:
    from trainer.run.config import comma_tuple

    p = add_report_command(subparsers, "rollout", run, "PPO rollout turns/s with 1, 2, 4 namespaces; graph vs "
                           "in-process cost of a turn", __doc__, JSON_KEYS)
    p.add_argument("--model", help="policy checkpoint (default: the embedded default, an untrained tiny model)")
    p.add_argument("--size", default="s", help="tiny model size when --model is not given (xs, s, m)")
    p.add_argument("--suite", choices=("low", "high"), default="low")
    p.add_argument("--envs", type=comma_tuple(int), default=(1, 2, 4), help="namespace counts to measure, e.g. 1,2,4")
    p.add_argument("--episodes-per-env", type=at_least(1), default=1,
                   help="episodes each namespace plays per measurement")
    p.add_argument("--max-new-tokens", type=at_least(1), default=64, help="response length limit per turn")
    p.add_argument("--temperature", type=float, default=1.0, help="sampling temperature, as rollouts sample")
    p.add_argument("--seed", type=int, default=0, help="sampling seed")
    p.add_argument("--image-size", type=at_least(1), default=112, help="camera image side")
