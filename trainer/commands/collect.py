"""`era collect`: scripted demonstrations through the real graph, recorded to one bag per run.

Starts the simulator with its expert and the reward node (`era launch`), and `era record` on the same
namespace, then runs the requested episodes (trainer.epl.demonstrations); every observation, action, sim
state and reward of every turn lands in the bag exactly as DDS delivered it. Prints expert success per
subset. `--resets-only` records just the scene of each reset, without the expert: many fresh scenes for
the grounding priors, cheaply.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

from era_ros.report import add_report_command, at_least, report


def run(args) -> int:
    out = Path(args.output or f"bags/recordings/collect_{args.suite}_{time.strftime('%Y%m%d_%H%M%S')}")
    if out.exists():
        print(f"era collect: error: {out} already exists", file=sys.stderr)
        return 2
    from trainer.epl.demonstrations import collect

    start = time.monotonic()
    result = collect(args.suite, args.subsets, args.episodes, args.split, out, args.image_size,
                     args.namespace, args.storage, args.first_index, resets_only=args.resets_only,
                     mistake_rate=args.mistake_rate)
    result["wall_s"] = time.monotonic() - start
    if args.resets_only:
        report(f"Scenes (resets only) through the graph -> {out} ({result['wall_s']:.0f} s)", ["scenes"],
               [[result["scenes"]]], result, args.json)
        return 0
    rows = [[s, v["episodes"], v["success"], f"{v['success_rate']:.0%}"] for s, v in result["subsets"].items()]
    report(f"Expert demonstrations through the graph -> {out} ({result['wall_s']:.0f} s)",
           ["subset", "episodes", "success", "rate"], rows, result, args.json)
    return 0


def register(subparsers) -> None:
    p = add_report_command(subparsers, "collect", run, "record scripted demonstrations through the ROS graph",
                           __doc__, "bag, suite, split, wall_s, subsets{name: {episodes, success, success_rate, mean_return}} "
                           "(--resets-only: scenes instead of subsets).")
    p.add_argument("--suite", choices=["low", "high"], required=True, help="task level")
    p.add_argument("--subsets", nargs="+", default=["base", "complex", "visual"], help="subsets to collect")
    p.add_argument("--episodes", type=at_least(1), default=10, help="episodes per subset")
    p.add_argument("--split", choices=["train", "eval"], default="train",
                   help="train: training seeds (demonstrations); eval: the fixed evaluation list")
    p.add_argument("--first-index", type=at_least(0), default=0, help="index of the first episode of each subset")
    p.add_argument("--image-size", type=at_least(1), default=224, help="camera image side in pixels")
    p.add_argument("--namespace", default="/collect", help="namespace of the collection graph")
    p.add_argument("--storage", choices=["mcap", "sqlite3"], default="mcap", help="bag storage plugin")
    p.add_argument("-o", "--output", help="bag folder (default bags/recordings/collect_<suite>_<time>)")
    p.add_argument("--mistake-rate", type=float, default=0.0, help="chance per turn that the expert makes a "
                   "mistake the simulator refuses, then repairs it (demonstrations of reflection on an error)")
    p.add_argument("--resets-only", action="store_true", help="record only each episode's first observation and "
                   "sim state (no expert): fresh scenes for the low-level grounding priors")
