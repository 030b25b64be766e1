"""`era demo` (what `make demo` runs): the ERA pipeline end to end on the CPU, with nothing downloaded.

1. collect scripted demonstrations through the ROS graph into a bag (sim + expert + reward + recorder);
2. Embodied Prior Learning, ERA's curriculum by default: the environment-anchored priors from a pool of
   fresh scenes (or task plans), then the trajectory-augmented priors built from that bag, from the tiny
   Qwen2.5-VL-architecture model built offline (or from `--model`, any Qwen2.5-VL folder);
3. online RL: turn-level PPO from the EPL model, the trainer acting in two namespaces over DDS, on the
   demonstrated training episodes;
4. the untrained, EPL-only and EPL+RL models each run as the agent node through the evaluation harness,
   on the demonstrated (seen) training episodes and on held-out evaluation episodes, and the table of all
   three is printed, with the run folder holding the curves, metrics, a GIF and every result.
Every budget is a flag, so the same command scales up on a GPU; docs/results.md ("The demo") has a default run.
"""
from __future__ import annotations

import time
from pathlib import Path

from era_ros.report import add_report_command, at_least, report


def run(args) -> int:
    from trainer.pipeline.demo import run_demo
    from trainer.pipeline.stages import Budgets
    from trainer.run.config import config_from_args

    b = config_from_args(Budgets, args)
    work = Path(args.workdir or f"runs/demo_{time.strftime('%Y%m%d_%H%M%S')}")
    work.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    say = lambda text: print(f"[demo {time.monotonic() - start:5.0f} s] {text}", flush=True)  # noqa: E731

    data_out, columns, rows = run_demo(b, work, args.curricula, args.model, args.seed, args.gif, say)
    report(f"ERA demo ({b.suite} level, {data_out['wall_s'] / 60:.1f} min). Success (mean return) on the "
           f"demonstrated training episodes and on held-out evaluation episodes. Run folder {work}: results.json, "
           f"table.md, epl_*/loss.png, ppo/curves.png and metrics.csv, eval/model*/*/episodes.jsonl"
           + (", eval/model*/*/gifs/" if args.gif else ""), ["agent"] + columns, rows, data_out, args.json)
    return 0


def register(subparsers) -> None:
    from trainer.epl.curriculum import CURRICULA
    from trainer.pipeline.stages import Budgets
    from trainer.run.config import add_config_flags

    p = add_report_command(subparsers, "demo", run, "the main job end to end on the embedded default (make demo)",
                           __doc__, "collect, epl{curriculum: {first_loss, final_loss, steps, seconds}}, "
                           "ppo[metrics rows], eval{agent: {seen, eval: era eval result}}, wall_s, workdir.")
    p.add_argument("--curricula", nargs="+", default=["env_anc+traj_aug"],
                   choices=[c for c in CURRICULA if not c.startswith("ext_know")],
                   help="EPL curricula to compare, each training its own copy of the model; PPO starts from the "
                        "first. The default is ERA's: environment-anchored, then trajectory-augmented priors (the "
                        "ext_know ones need a QA file: era train epl --external)")
    p.add_argument("--model", default="", help="start from this Qwen2.5-VL folder instead of a fresh tiny model")
    p.add_argument("--gif", type=at_least(0), default=1,
                   help="GIFs of the last model's first N episodes of each evaluation")
    p.add_argument("--seed", type=int, default=0, help="model init, data order and rollout seed")
    p.add_argument("--workdir", help="where bags, models and results go (default runs/demo_<time>); an "
                   "interrupted demo given the same folder goes on from its last finished stage")
    add_config_flags(p, Budgets)
