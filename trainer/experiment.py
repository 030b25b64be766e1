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
cells start from) and each finished cell are kept under OUT/NAME, so a rerun does only what is missing.
The results go to results.json, table.md and plot.png there.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

from era_ros.cli.errors import InputError
from era_ros.cli.report import add_report_command, report

EXPERIMENTS = {
    "priors": {"raw": {"curriculum": "raw"}, "traj-aug": {"curriculum": "traj_aug"},
               "env-anc, raw": {"curriculum": "env_anc+raw"}, "env-anc, traj-aug (ERA)": {"curriculum": "env_anc+traj_aug"}},
    "context": {"history 0": {"context.history_steps": 0},
                "history 1 (ERA)": {"context.history_steps": 1},
                "history 3": {"context.history_steps": 3},
                "history 5": {"context.history_steps": 5},
                "full history": {"context.history_steps": "none"},
                "history 1 w/o self-summarization": {"context.history_steps": 1, "context.keep_reflection": False}},
    "rewards": {"EPL only": {}, "outcome": {"reward": "outcome"}, "+ subgoal": {"reward": "subgoal"},
                "+ behaviour": {"reward": "behavior"}, "all (ERA)": {"reward": "all"}},
    "gae": {"EPL only": {}, "token-level": {"gae": "token"}, "bi-level": {"gae": "bi"},
            "turn-level (ERA)": {"gae": "turn"}},
}


def slug(cell: str) -> str:
    """A cell's name as a file and ROS name part: a run of other characters becomes one underscore (a ROS
    name may not hold two in a row)."""
    return "_".join("".join(c if c.isalnum() else " " for c in cell).split())


def run_cell(name: str, settings: dict, b, work: Path, seed: int, say) -> dict:
    from trainer import pipeline

    cell = work / "cells" / f"{slug(name)}_s{seed}"
    model0 = pipeline.initial_model(b, work / f"model_init_s{seed}", seed)
    progress = lambda line: say("   " + line)  # noqa: E731
    if "curriculum" in settings:   # priors: EPL of a fresh model, then evaluation
        curriculum = settings["curriculum"]
        data = lambda: pipeline.curriculum_samples(b, work, curriculum, "/exp_scenes")  # noqa: E731
        fitted = pipeline.epl(b, model0, curriculum, data, cell / "epl", seed)
        return {"epl": fitted, **pipeline.seen_and_heldout(b, str(cell / "epl"), cell, f"/exp_{slug(name)}_s{seed}", progress)}
    base = work / f"epl_raw_s{seed}"   # the context and RL cells share one EPL model per seed
    pipeline.epl(b, model0, "raw", lambda: pipeline.curriculum_samples(b, work, "raw"), base, seed)
    if not settings or any(k.startswith("context.") for k in settings):   # no RL: the EPL model itself
        return pipeline.seen_and_heldout(b, str(base), cell, f"/exp_{slug(name)}_s{seed}", progress, agent_params=settings)
    actor, rows = pipeline.ppo(b, base, cell / "ppo", seed, **settings)
    return {"ppo": rows, **pipeline.seen_and_heldout(b, str(actor), cell, f"/exp_{slug(name)}_s{seed}", progress)}


def summary(cells: dict[str, dict[int, dict]]) -> dict[str, dict]:
    """Per cell: success rate on the seen and held-out episodes for each seed and their mean, the mean
    return over seeds (it still moves when no cell succeeds), and the held-out input tokens per turn."""
    def mean(values):
        return sum(values) / len(values) if values else None

    out = {}
    for name, by_seed in cells.items():
        row = {"seeds": sorted(by_seed)}
        for key in ("seen", "eval"):
            runs = [r[key]["subsets"] for r in by_seed.values() if key in r]
            per_seed = [mean([s["success_rate"] for s in subs.values()]) for subs in runs]
            row[key] = {"per_seed": per_seed, "mean": mean(per_seed),
                        "return": mean([mean([s["mean_return"] for s in subs.values()]) for subs in runs])}
        tokens = [s["input_tokens"] for r in by_seed.values() if "eval" in r for s in r["eval"]["subsets"].values()
                  if s["input_tokens"] is not None]
        row["input_tokens"] = mean(tokens)
        out[name] = row
    return out


def markdown(name: str, rows: dict[str, dict]) -> str:
    def rates(v) -> str:
        return "—" if v["mean"] is None else f"{100 * v['mean']:.0f} % (" + ", ".join(f"{100 * x:.0f}" for x in v["per_seed"]) + ")"

    def tokens(v) -> str:
        return "" if v is None else f"{v:.0f}"

    def returns(r) -> str:
        return " / ".join("—" if r[k]["return"] is None else f"{r[k]['return']:+.2f}" for k in ("seen", "eval"))

    head = (f"| {name} | seeds | demonstrated: mean (per seed) | held-out: mean (per seed) | mean return: "
            "demonstrated / held-out | input tokens / turn |\n")
    return head + "|---|---|---|---|---|---|\n" + "".join(
        f"| {cell} | {len(r['seeds'])} | {rates(r['seen'])} | {rates(r['eval'])} | {returns(r)} "
        f"| {tokens(r['input_tokens'])} |\n" for cell, r in rows.items())


def plot(path: Path, title: str, rows: dict[str, dict]) -> None:
    """Bars of the mean success per cell (seen, held-out), each seed's rate as a dot on its bar."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.6 + 1.4 * len(rows), 3.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for offset, key, label in ((-0.2, "seen", "demonstrated"), (0.2, "eval", "held-out")):
        for i, r in enumerate(rows.values()):
            v = r[key]
            if v["mean"] is None:
                continue
            ax.bar(i + offset, 100 * v["mean"], width=0.38, color="C0" if key == "seen" else "C1",
                   label=label if i == 0 else None)
            ax.plot([i + offset] * len(v["per_seed"]), [100 * x for x in v["per_seed"]], "k.")
    ax.set_xticks(range(len(rows)), list(rows), rotation=15, fontsize=8)
    ax.set_ylabel("success %")
    ax.set_ylim(0, 105)
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def run(args) -> int:
    from trainer import pipeline
    from trainer.evaluate import percent
    from trainer.run_config import config_from_args

    if args.name not in EXPERIMENTS:
        raise InputError(f"unknown experiment '{args.name}' (choose from {', '.join(EXPERIMENTS)})")
    b = config_from_args(pipeline.Budgets, args)
    work = Path(args.out) / args.name
    work.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    say = lambda text: print(f"[experiment {args.name} {time.monotonic() - start:5.0f} s] {text}", flush=True)  # noqa: E731
    pipeline.collect_demonstrations(b, work / "demos", namespace="/exp_collect")
    if not b.max_new_tokens:
        model0 = pipeline.initial_model(b, work / "model_init_s0", 0)
        b.max_new_tokens = pipeline.response_limit(model0, pipeline.curriculum_samples(b, work, "traj_aug"))
    cells: dict[str, dict[int, dict]] = {}
    for seed in args.seeds:
        for name, settings in EXPERIMENTS[args.name].items():
            done = work / "cells" / f"{slug(name)}_s{seed}.json"
            if not done.exists():
                say(f"cell '{name}', seed {seed}")
                done.parent.mkdir(parents=True, exist_ok=True)
                done.write_text(json.dumps(run_cell(name, settings, b, work, seed, say), default=str))
            cells.setdefault(name, {})[seed] = json.loads(done.read_text())
    rows = summary(cells)
    title = f"era experiment {args.name} ({b.suite}/{b.subset}, {b.train_episodes} demonstrations, seeds {list(args.seeds)})"
    (work / "results.json").write_text(json.dumps({"experiment": args.name, "budgets": asdict(b), "cells": rows},
                                                  indent=2) + "\n")
    (work / "table.md").write_text(f"{title}\n\n" + markdown(args.name, rows))
    plot(work / "plot.png", title, rows)
    report(f"{title}; results in {work}",
           [args.name, "seeds", "demonstrated", "held-out", "return demonstrated", "return held-out", "input tokens"],
           [[c, len(r["seeds"]), percent(r["seen"]["mean"], ""), percent(r["eval"]["mean"], ""),
             *("" if r[k]["return"] is None else round(r[k]["return"], 2) for k in ("seen", "eval")),
             "" if r["input_tokens"] is None else round(r["input_tokens"])] for c, r in rows.items()],
           {"experiment": args.name, "cells": rows, "out": str(work)}, args.json)
    return 0


def register(subparsers) -> None:
    from trainer.pipeline import Budgets
    from trainer.run_config import add_config_flags, comma_tuple

    p = add_report_command(subparsers, "experiment", run, "the paper's ablations on our suites (priors, context, "
                           "rewards, gae), resumable", __doc__,
                           "experiment, out, cells{cell: {seeds, seen{per_seed, mean, return}, "
                           "eval{per_seed, mean, return}, input_tokens}}.")
    p.add_argument("name", metavar="NAME", help=f"the ablation: {', '.join(EXPERIMENTS)}")
    p.add_argument("--out", default="runs/experiments", help="experiments folder; NAME's cells go in OUT/NAME")
    p.add_argument("--seeds", type=comma_tuple(int), default=(0, 1), help="seeds of every cell, e.g. 0,1")
    add_config_flags(p, Budgets)
