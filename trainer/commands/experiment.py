"""`era experiment NAME`: the paper's ablations on our suites, each cell run with every seed and scored
on the demonstrated (seen) and on held-out episodes.

- `priors`: which EPL priors (the paper's prior-dataset table): raw, traj-aug, env-anc then raw, and
  ERA's env-anc then traj-aug, each from a fresh model.
- `context`: the interaction history the agent sees (the paper's context-length table): 0, 1 (ERA's
  self-summarization), 3 and 5 previous turns and the full history, and 1 turn without the
  reflection kept ("w/o self-summarization"); success and input tokens per turn, one EPL model per seed.
- `rewards`: the reward components of PPO: outcome only, + subgoal, + behaviour, all.
- `gae`: the advantage estimator of PPO: token-level, bi-level, turn-level (ERA's).

The two PPO ablations also score the EPL model they all start from ("EPL only"), so a table shows what
RL added, if anything, beside what each variant did.

The shared stages (demonstrations, the environment-anchored pool, the EPL model the context and RL
cells start from) and each finished cell are kept under OUT/NAME, so a rerun does only what is missing
(trainer.pipeline.ablations). The results go to results.json, table.md and plot.png there.
"""
from __future__ import annotations

import time

from era_ros.report import add_report_command, percent, report
from trainer.pipeline.ablations import EXPERIMENTS, run_experiment


def run(args) -> int:
    from trainer.pipeline.stages import Budgets
    from trainer.run.config import config_from_args

    b = config_from_args(Budgets, args)
    start = time.monotonic()
    say = lambda text: print(f"[experiment {args.name} {time.monotonic() - start:5.0f} s] {text}", flush=True)  # noqa: E731
    title, rows, work = run_experiment(args.name, b, args.out, args.seeds, say)
    report(f"{title}; results in {work}",
           [args.name, "seeds", "demonstrated", "held-out", "return demonstrated", "return held-out", "input tokens"],
           [[c, len(r["seeds"]), percent(r["seen"]["mean"], ""), percent(r["eval"]["mean"], ""),
             *("" if r[k]["return"] is None else round(r[k]["return"], 2) for k in ("seen", "eval")),
             "" if r["input_tokens"] is None else round(r["input_tokens"])] for c, r in rows.items()],
           {"experiment": args.name, "cells": rows, "out": str(work)}, args.json)
    return 0


def register(subparsers) -> None:
    from trainer.pipeline.stages import Budgets
    from trainer.run.config import add_config_flags, comma_tuple

    p = add_report_command(subparsers, "experiment", run, "the paper's ablations on our suites (priors, context, "
                           "rewards, gae), resumable", __doc__,
                           "experiment, out, cells{cell: {seeds, seen{per_seed, mean, return}, "
                           "eval{per_seed, mean, return}, input_tokens}}.")
    p.add_argument("name", metavar="NAME", help=f"the ablation: {', '.join(EXPERIMENTS)}")
    p.add_argument("--out", default="runs/experiments", help="experiments folder; NAME's cells go in OUT/NAME")
    p.add_argument("--seeds", type=comma_tuple(int), default=(0, 1), help="seeds of every cell, e.g. 0,1")
    add_config_flags(p, Budgets)
