"""`era eval`: the evaluation harness (trainer.evaluation.harness) from the command line. Episodes of
chosen subsets, spread over N graphs at once, scored per subset the way the paper's tables are; the table
printed, and with `--out DIR` result.json, table.md, episodes.jsonl and GIFs written there.
"""
from __future__ import annotations

import yaml

from era_ros.contract.subsets import SUBSETS
from era_ros.errors import InputError
from era_ros.report import add_report_command, at_least, percent, report
from trainer.evaluation import harness
from trainer.evaluation.harness import ACTORS, AVERAGES, evaluate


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
                      attach=args.attach, record=args.record)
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
                           harness.__doc__, "model, suite, split, namespaces, turns, turns_per_s, wall_s, seen, unseen, avg, "
                           "subsets{name: {episodes, success, success_rate, progress, mean_steps, invalid_rate, "
                           "unparsable_rate, input_tokens, mean_return}}.")
    p.add_argument("--model", default="", help="checkpoint folder (empty: the untrained embedded default)")
    p.add_argument("--actor", choices=ACTORS, default="agent",
                   help="who acts: the agent node running --model, or the simulator's scripted expert")
    p.add_argument("--suite", choices=["low", "high"], default="low", help="task level")
    p.add_argument("--subsets", nargs="+", default=list(SUBSETS), help="evaluation subsets")
    p.add_argument("--episodes", type=at_least(1), default=10, help="episodes per subset (the list has 50)")
    p.add_argument("--namespaces", type=at_least(1), default=1,
                   help="graphs run side by side (/eval0, /eval1, ...), episodes shared out among them; "
                        "the CPU threads are divided among their models")
    p.add_argument("--attach", nargs="+", metavar="NAMESPACE",
                   help="drive graphs already running (each a driver, an actor and a reward node, on this host or "
                        "another of the same ROS_DOMAIN_ID) instead of starting any; --actor says what acts there")
    p.add_argument("--split", choices=["eval", "train"], default="eval",
                   help="episode list: the fixed evaluation episodes, or the training episodes EPL saw")
    p.add_argument("--first-index", type=at_least(0), default=0, help="first episode index of each subset")
    p.add_argument("--image-size", type=at_least(1), default=112, help="camera image side (match the model's training)")
    p.add_argument("--max-new-tokens", type=int, default=None,
                   help="agent response length limit (default: the agent node's; a cut-off response has no action)")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="a further agent node parameter, as `ros2 run` takes it (-p sampling.temperature:=0.7)")
    p.add_argument("--out", help="folder for result.json, table.md, episodes.jsonl and the GIFs")
    p.add_argument("--record", metavar="DIR", help="record each graph's episodes to a bag DIR/<namespace> (the "
                   "turn topics, as `era collect` records them: EPL-ready, replayable)")
    p.add_argument("--gif", type=at_least(0), default=0, help="with --out: GIFs of the first N episodes of each subset")
