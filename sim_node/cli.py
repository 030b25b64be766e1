"""`era sim experts` (scripted-expert success per subset), `era sim plans` (the expert's plans of many
training episodes, for the environment-anchored priors) and `era bench sim` (reset, action and render
timings, or the in-process replay of recorded turns), printed with era_ros.report so scripts can read
the last JSON line."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from era_ros.agent_framework.reward import RewardTracker
from era_ros.errors import InputError
from era_ros.report import add_report_command, at_least, report
from era_ros.contract.driver import action_violation
from era_ros.contract.messages import HIGH, AgentAction
from era_ros.contract.subsets import EVAL_EPISODES, SUBSETS
from sim_node.suites import SUITES, make_simulator

EXPERTS_DOC = "Every scripted expert through the simulator core, no ROS: the ceiling an agent is measured against."
PLANS_DOC = ("The pool of the high-level environment-anchored priors (masked action modeling, action "
             "sequence reordering), which the paper builds from the whole training set rather than from the "
             "recorded demonstrations: one JSON line per training episode the expert solved, {episode_id, "
             "subset, index, split, task_type, instruction, actions: [skill names]}. `era dataset stats "
             "--plans FILE` and `era train epl --plans FILE` read it; a robot user's own planner can write it.")
BENCH_DOC = ("Mean reset, step and render times of expert episodes; a step renders its observation once, so "
             "the action's own cost is the difference.")



def run_expert(sim, subset: str, index: int, split: str = "eval") -> tuple[bool, int]:
    """One episode driven by the scripted expert: (success, steps)."""
    _, obs = sim.reset(subset, index, split)
    while not obs.done:
        obs = sim.step(sim.expert().action)
    return obs.success, obs.step


def experts(args) -> int:
    suites = SUITES if args.suite == "all" else (args.suite,)
    subsets = SUBSETS if args.subset == "all" else (args.subset,)
    rows, data = [], {}
    start = time.perf_counter()
    for suite in suites:
        sim = make_simulator(suite, args.image_size)
        for subset in subsets:
            t0 = time.perf_counter()
            results = [run_expert(sim, subset, i, args.split) for i in range(args.episodes)]
            wins = sum(ok for ok, _ in results)
            steps = sum(n for _, n in results) / len(results)
            rows.append([suite, subset, args.episodes, wins, 100.0 * wins / args.episodes, steps,
                         time.perf_counter() - t0])
            data.setdefault(suite, {})[subset] = {"episodes": args.episodes, "success": wins,
                                                  "success_rate": wins / args.episodes, "mean_steps": steps}
        sim.close()
    data["wall_s"] = time.perf_counter() - start
    report(f"Scripted expert success ({args.split} split, {data['wall_s']:.1f} s)",
           ["suite", "subset", "episodes", "success", "success %", "mean steps", "wall s"], rows, data, args.json)
    failing = [r for r in rows if r[4] < 95.0]
    return 1 if failing else 0


def replay(path: str, as_json: bool) -> int:
    """Step recorded episodes in this process, as the driver and reward nodes would over the graph
    (action check, step or refusal, sim state, reward), without ROS and without the model: the in-process
    side of `era bench rollout`. The file: {suite, image_size, episodes: [{subset, index, split, seed,
    actions: [AgentAction fields]}]}."""
    try:
        spec = json.loads(Path(path).read_text())
        suite, image_size, recorded = spec["suite"], spec["image_size"], spec["episodes"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a replay file ({type(exc).__name__}: {exc}); `era bench rollout` writes one") \
            from None
    sim = make_simulator(suite, image_size)
    rows, episodes, total = [], [], 0.0
    for ep in recorded:
        t0 = time.perf_counter()
        task, obs = sim.reset(ep["subset"], ep["index"], ep["split"], ep["seed"])
        tracker = RewardTracker()
        prev = sim.sim_state()
        tracker.reset(prev)
        for fields in ep["actions"]:
            action = AgentAction(**{**fields, "vector": tuple(fields["vector"])})
            reason = action_violation(action, sim.level, task.skills)
            obs = sim.reject(reason) if reason else sim.step(action)
            cur = sim.sim_state()
            tracker.step(prev, cur, action)
            prev = cur
        seconds = time.perf_counter() - t0
        total += seconds
        episodes.append({"steps": obs.step, "success": bool(obs.success), "done": bool(obs.done), "seconds": seconds})
        rows.append([ep["subset"], ep["index"], obs.step, obs.success, seconds])
    sim.close()
    turns = sum(len(ep["actions"]) for ep in recorded)
    data = {"episodes": episodes, "turns": turns, "seconds": total, "seconds_per_turn": total / max(turns, 1)}
    report(f"In-process replay of {turns} turns ({suite}, {image_size} px), resets included",
           ["subset", "index", "steps", "success", "seconds"], rows, data, as_json)
    return 0


def plans(args) -> int:
    """The expert's plan of each of many training episodes, executed to make sure it succeeds. Only a reset
    and the planner are needed (the image is never looked at), so thousands of plans take minutes."""
    sim = make_simulator(HIGH, args.image_size)
    written = failed = 0
    start = time.perf_counter()
    with Path(args.output).open("w") as out:
        for index in range(args.first_index, args.first_index + args.episodes):
            subset = args.subsets[index % len(args.subsets)]
            info, obs = sim.reset(subset, index, "train", args.seed)
            actions = []
            while not obs.done:
                step = sim.expert().action
                actions.append(step.skill_name)
                obs = sim.step(step)
            if not obs.success:
                failed += 1
                continue
            out.write(json.dumps({"episode_id": info.episode_id, "subset": subset, "index": index, "split": "train",
                                  "task_type": info.task_type, "instruction": info.instruction,
                                  "actions": actions, "skills": [[k.id, k.name] for k in info.skills]}) + "\n")
            written += 1
    sim.close()
    data = {"output": args.output, "plans": written, "failed": failed, "seconds": time.perf_counter() - start}
    report(f"Expert plans of high-level training episodes {args.first_index}..{args.first_index + args.episodes - 1}"
           f" in {data['seconds']:.0f} s -> {args.output}", ["plans", "expert failed (left out)"],
           [[written, failed]], data, args.json)
    return 0


def bench(args) -> int:
    if args.replay:
        return replay(args.replay, args.json)
    rows, data = [], {}
    for suite in SUITES:
        sim = make_simulator(suite, args.image_size)
        resets, actions, renders = [], [], []
        for i in range(args.episodes):
            t0 = time.perf_counter()
            sim.reset("base", i)
            resets.append(time.perf_counter() - t0)
            done = False
            while not done:
                action = sim.expert().action
                t0 = time.perf_counter()
                done = sim.step(action).done
                actions.append(time.perf_counter() - t0)
            for _ in range(3):
                t0 = time.perf_counter()
                sim.render()
                renders.append(time.perf_counter() - t0)
        sim.close()
        mean = lambda xs: sum(xs) / len(xs)   # noqa: E731
        render_ms = 1000 * mean(renders)
        # step() renders its observation once; the action's own cost is the rest
        row = {"reset_s": mean(resets), "step_s": mean(actions), "action_s": mean(actions) - render_ms / 1000,
               "render_ms": render_ms, "image_size": args.image_size, "actions": len(actions)}
        data[suite] = row
        rows.append([suite, row["reset_s"], row["step_s"], row["action_s"], row["render_ms"], len(actions)])
    report(f"Simulator timings ({args.image_size} px, {args.episodes} expert episodes per suite)",
           ["suite", "reset s", "step s", "action s (no render)", "render ms", "actions"], rows, data, args.json)
    return 0


def register(subparsers) -> None:
    parser = subparsers.add_parser("sim", help="the pybullet simulator core (no ROS)")
    sub = parser.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)
    p = add_report_command(sub, "experts", experts, "scripted expert success per subset", EXPERTS_DOC,
                           "{suite: {subset: {episodes, success, success_rate, mean_steps}}}, wall_s. "
                           "Exit code 1 if a subset is below 95 %.")
    p.add_argument("--suite", choices=SUITES + ("all",), default="all")
    p.add_argument("--subset", choices=SUBSETS + ("all",), default="all")
    p.add_argument("--episodes", type=at_least(1), default=EVAL_EPISODES,
                   help="episodes per subset (eval indices 0..N-1)")
    p.add_argument("--split", choices=("eval", "train"), default="eval")
    p.add_argument("--image-size", type=at_least(1), default=64,
                   help="observation size (success does not depend on it)")
    p = add_report_command(sub, "plans", plans, "expert task plans of high-level training episodes, as JSONL",
                           PLANS_DOC, "output, plans, failed, seconds.")
    p.add_argument("-o", "--output", required=True, help="JSONL file to write, one plan per line")
    p.add_argument("--episodes", type=at_least(1), default=1000, help="training episodes to plan")
    p.add_argument("--first-index", type=at_least(0), default=0, help="index of the first training episode")
    p.add_argument("--subsets", nargs="+", choices=SUBSETS, default=["base"], help="subsets, taken in turn")
    p.add_argument("--seed", type=int, default=0, help="training-episode seed (as `era collect` uses)")
    p.add_argument("--image-size", type=at_least(1), default=16,
                   help="observation size (the plan does not depend on it)")


def register_bench(subparsers) -> None:
    p = add_report_command(subparsers, "sim", bench, "simulator reset / action / render timings per suite", BENCH_DOC,
                           "{suite: {reset_s, step_s, action_s, render_ms, image_size, actions}}; with --replay: "
                           "episodes[{steps, success, done, seconds}], turns, seconds, seconds_per_turn.")
    p.add_argument("--replay", metavar="FILE", help="time these recorded episodes in process instead "
                   "(JSON written by `era bench rollout`)")
    p.add_argument("--episodes", type=at_least(1), default=3, help="expert episodes per suite")
    p.add_argument("--image-size", type=at_least(1), default=500, help="observation size (the paper's 500)")


def main(argv: list[str] | None = None) -> int:
    """Run the verbs without the `era` umbrella: `python -m sim_node.cli experts ...` / `plans ...` / `bench ...`."""
    parser = argparse.ArgumentParser(prog="python -m sim_node.cli")
    sub = parser.add_subparsers(dest="top", required=True)
    register(sub)
    bench_parser = sub.add_parser("bench").add_subparsers(dest="target", required=True)
    register_bench(bench_parser)
    argv = sys.argv[1:] if argv is None else argv
    args = parser.parse_args(["sim", *argv] if argv and argv[0] in ("experts", "plans") else argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
