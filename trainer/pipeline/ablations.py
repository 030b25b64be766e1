"""The paper's ablations over the pipeline's stages (trainer.pipeline.stages): the cells of each
experiment, how one cell is run for one seed, and the summary, table and plot of a finished experiment.

The shared stages (demonstrations, the environment-anchored pool, the EPL model the context and RL cells
start from) and each finished cell are kept under the experiment's folder, so a rerun does only what is
missing.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from era_ros.errors import InputError
from trainer.run.folder import RunFolder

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
    from trainer.pipeline import stages as pipeline   # torch and rclpy: not for `era --help`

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


def run_experiment(name: str, b, out: Path, seeds, say) -> tuple[str, dict[str, dict], Path]:
    """Every cell of experiment ``name`` with every seed, each skipped if already on disk; writes
    results.json, table.md and plot.png in OUT/NAME and returns (title, summary rows, that folder)."""
    from trainer.pipeline import stages as pipeline

    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment '{name}' (choose from {', '.join(EXPERIMENTS)})")
    folder = RunFolder(Path(out) / name).create()
    work = folder.path
    pipeline.collect_demonstrations(b, work / "demos", namespace="/exp_collect")
    if not b.max_new_tokens:
        model0 = pipeline.initial_model(b, work / "model_init_s0", 0)
        b.max_new_tokens = pipeline.response_limit(model0, pipeline.curriculum_samples(b, work, "traj_aug"))
    cells: dict[str, dict[int, dict]] = {}
    for seed in seeds:
        for cell, settings in EXPERIMENTS[name].items():
            done = work / "cells" / f"{slug(cell)}_s{seed}.json"
            if not done.exists():
                say(f"cell '{cell}', seed {seed}")
                done.parent.mkdir(parents=True, exist_ok=True)
                done.write_text(json.dumps(run_cell(cell, settings, b, work, seed, say), default=str))
            cells.setdefault(cell, {})[seed] = json.loads(done.read_text())
    rows = summary(cells)
    title = f"era experiment {name} ({b.suite}/{b.subset}, {b.train_episodes} demonstrations, seeds {list(seeds)})"
    folder.write_json("results.json", {"experiment": name, "budgets": asdict(b), "cells": rows})
    (work / "table.md").write_text(f"{title}\n\n" + markdown(name, rows))
    plot(work / "plot.png", title, rows)
    return title, rows, work
