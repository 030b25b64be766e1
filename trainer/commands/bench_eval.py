"""`era bench eval`: evaluation turns/s with 1, 2, ... graphs side by side, on the same episodes in one run.

Each count runs the same episode list through `era eval`'s harness (trainer.evaluation.harness), so the figures
differ only in how many sim / agent / reward graphs share the machine. Unlike PPO rollouts, an evaluation
graph runs its own agent node, so the model is loaded once per graph and the cores are divided among
them; the gain is what the sim, reward and DDS parts of one graph leave idle. Outcomes per episode are
compared too: with greedy decoding they must not depend on the count.
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

from era_ros.report import add_report_command, at_least, report

JSON_KEYS = "model, suite, subsets, episodes, runs[{namespaces, turns, turns_per_s, wall_s}], same_outcomes."


def run(args) -> int:
    from trainer.evaluation.harness import evaluate

    work = Path(tempfile.mkdtemp(prefix="era-bench-eval-"))
    runs, outcomes = [], []
    for n in args.namespaces:
        out = work / f"ns{n}"
        result = evaluate(args.model, args.suite, args.subsets, args.episodes, args.image_size,
                          namespace=f"/bench_eval_n{n}_g", max_new_tokens=args.max_new_tokens, namespaces=n,
                          agent_params={"tiny_size": args.size}, progress=lambda _: None, workdir=out, out=out)
        runs.append({"namespaces": n, "turns": result["turns"], "turns_per_s": result["turns_per_s"],
                     "wall_s": result["wall_s"]})
        lines = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
        outcomes.append([(e["subset"], e["index"], e["success"], e["steps"], e["unparsable"]) for e in lines])
    base = runs[0]["turns_per_s"]
    data = {"model": args.model or f"untrained tiny-{args.size}", "suite": args.suite, "subsets": args.subsets,
            "episodes": args.episodes, "runs": runs, "same_outcomes": all(o == outcomes[0] for o in outcomes)}
    rows = [[r["namespaces"], r["turns"], r["turns_per_s"], r["turns_per_s"] / base, r["wall_s"]] for r in runs]
    report(f"era eval throughput ({data['model']}, {args.suite} {'/'.join(args.subsets)}, {args.episodes} episodes "
           f"per subset, up to {args.max_new_tokens} new tokens); per-episode outcomes "
           + ("identical" if data["same_outcomes"] else "DIFFER") + " across the counts",
           ["namespaces", "turns", "turns/s", "vs first", "wall s"], rows, data, args.json)
    return 0


def register(subparsers) -> None:
    from trainer.run.config import comma_tuple

    p = add_report_command(subparsers, "eval", run, "era eval turns/s with 1 vs 2 (or more) namespaces",
                           __doc__, JSON_KEYS)
    p.add_argument("--model", default="", help="checkpoint folder (empty: the untrained embedded default)")
    p.add_argument("--size", default="xs", help="embedded default size when --model is not given (xs, s, m)")
    p.add_argument("--suite", choices=("low", "high"), default="low")
    p.add_argument("--subsets", nargs="+", default=["base"], help="subsets to run")
    p.add_argument("--episodes", type=at_least(1), default=4, help="episodes per subset, the same list for every count")
    p.add_argument("--namespaces", type=comma_tuple(int), default=(1, 2), help="graph counts to compare, e.g. 1,2")
    p.add_argument("--max-new-tokens", type=at_least(1), default=64, help="response length limit per turn")
    p.add_argument("--image-size", type=at_least(1), default=112, help="camera image side")
