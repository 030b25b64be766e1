"""`era collect`: scripted demonstrations through the real graph, recorded to one bag per run.

Starts the simulator with its expert and the reward node (`era launch`), and `era record` on the same
namespace, then runs the requested episodes; every observation, action, sim state and reward of every
turn lands in the bag exactly as DDS delivered it. Episode boundaries are recoverable from the episode
ids (era_ros.bags.reader groups by them). Prints expert success per subset. `--resets-only` records just
the scene of each reset, without the expert: many fresh scenes for the grounding priors, cheaply.
"""
from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import time
from pathlib import Path

from era_ros.cli.report import add_report_command, report
from era_ros.contract import topics
from era_ros.graph.episode_client import subset_summary
from era_ros.graph.runner import running_graph

RECORDED = [topics.OBSERVATION, topics.TASK_INFO, topics.SIM_STATE, topics.ACTION, topics.REWARD]


def wait_for_recorder(client, timeout: float = 60.0) -> None:
    """Block until the recorder reads every recorded topic in the client's graph: from then on each reset
    counts its readers, and the driver holds the episode's first messages back until it matched them."""
    deadline = time.monotonic() + timeout
    for topic in RECORDED:
        name = f"{client.namespace}/{topic}"
        while not any(i.node_name == "recorder" for i in client.node.get_subscriptions_info_by_topic(name)):
            if time.monotonic() > deadline:
                raise RuntimeError(f"the recorder did not subscribe {name} within {timeout:.0f} s")
            time.sleep(0.05)


@contextlib.contextmanager
def recording(out: Path, namespace: str, storage: str = "mcap"):
    """`era record` of one namespace's turn topics in a process of its own, stopped with SIGINT on exit
    (camera/image_raw and objects repeat what the observation carries: not recorded, half the bag size)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    recorder = subprocess.Popen([sys.executable, "-m", "era_ros.cli", "record", "-o", str(out), "--namespace",
                                 namespace, "--storage", storage, "--topics", *RECORDED],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        yield
    finally:
        recorder.send_signal(signal.SIGINT)
        log, _ = recorder.communicate(timeout=60)
    if recorder.returncode != 0:
        raise RuntimeError(f"the recorder of {namespace} failed (exit {recorder.returncode}):\n{log}")


def collect(suite: str, subsets: list[str], episodes: int, split: str, out: Path, image_size: int,
            namespace: str = "/collect", storage: str = "mcap", first_index: int = 0, progress=print,
            resets_only: bool = False, mistake_rate: float = 0.0) -> dict:
    """Expert episodes (with refused mistakes and their repair at ``mistake_rate``), or with
    ``resets_only`` just the first observation and sim state of each episode (a fresh scene and its object
    table, no expert): the pool of the low-level grounding priors."""
    parameters = {"suite": suite, "image_size": image_size} | ({"mistake_rate": mistake_rate} if mistake_rate else {})
    nodes = [{"name": "sim_node", "executable": "era-sim-node" if resets_only else "era-expert-node",
              "parameters": parameters}]
    if not resets_only:    # nothing is acted on or rewarded when the scenes are only reset
        nodes.append({"name": "reward_node", "executable": "era-reward-node"})
    with recording(out, namespace, storage), running_graph(nodes, namespace, driver_only=resets_only) as client:
        wait_for_recorder(client)
        if resets_only:
            scenes = 0
            for subset in subsets:
                for index in range(first_index, first_index + episodes):
                    client.reset(subset, index, split)
                    scenes += 1
                    if scenes % 100 == 0:
                        progress(f"[collect] {suite}: {scenes} scenes")
        else:
            results = client.run_episodes(subsets, episodes, split, first_index, on_episode=lambda r: progress(
                f"[collect] {suite}/{r.subset}/{split}/{r.index}: success={r.success} steps={r.steps}"))
        time.sleep(1.0)  # the last rewards (or the last scene) reach the recorder too
    if resets_only:
        return {"bag": str(out), "suite": suite, "split": split, "scenes": scenes}
    return {"bag": str(out), "suite": suite, "split": split, "subsets": subset_summary(results)}


def run(args) -> int:
    out = Path(args.output or f"bags/recordings/collect_{args.suite}_{time.strftime('%Y%m%d_%H%M%S')}")
    if out.exists():
        print(f"era collect: error: {out} already exists", file=sys.stderr)
        return 2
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
    p.add_argument("--episodes", type=int, default=10, help="episodes per subset")
    p.add_argument("--split", choices=["train", "eval"], default="train",
                   help="train: training seeds (demonstrations); eval: the fixed evaluation list")
    p.add_argument("--first-index", type=int, default=0, help="index of the first episode of each subset")
    p.add_argument("--image-size", type=int, default=224, help="camera image side in pixels")
    p.add_argument("--namespace", default="/collect", help="namespace of the collection graph")
    p.add_argument("--storage", choices=["mcap", "sqlite3"], default="mcap", help="bag storage plugin")
    p.add_argument("-o", "--output", help="bag folder (default bags/recordings/collect_<suite>_<time>)")
    p.add_argument("--mistake-rate", type=float, default=0.0, help="chance per turn that the expert makes a "
                   "mistake the simulator refuses, then repairs it (demonstrations of reflection on an error)")
    p.add_argument("--resets-only", action="store_true", help="record only each episode's first observation and "
                   "sim state (no expert): fresh scenes for the low-level grounding priors")
