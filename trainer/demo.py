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
Every budget is a flag, so the same command scales up on a GPU; docs/results.md has a default run.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from era_ros.cli.report import add_report_command, report


def run(args) -> int:
    from trainer import pipeline
    from trainer.evaluate import main_table
    from trainer.run_config import config_from_args

    b = config_from_args(pipeline.Budgets, args)
    work = Path(args.workdir or f"runs/demo_{time.strftime('%Y%m%d_%H%M%S')}")
    work.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    say = lambda text: print(f"[demo {time.monotonic() - start:5.0f} s] {text}", flush=True)  # noqa: E731

    say(f"1/4 collecting {b.train_episodes} expert demonstrations ({b.suite}/{b.subset}, train split)")
    collected = pipeline.collect_demonstrations(b, work / "demos", namespace="/demo_collect")
    if any("env_anc" in c for c in args.curricula):
        say(f"   and the environment-anchored pool: {10 * b.train_episodes} fresh "
            + ("scenes" if b.suite == "low" else "task plans") + " of later training episodes")
    data = {c: pipeline.curriculum_samples(b, work, c, "/demo_scenes") for c in args.curricula}
    for c, samples in data.items():
        say(f"   {c}: " + ", ".join(f"{len(v)} {k} samples" for k, v in samples.items()))

    model0 = Path(args.model) if args.model else pipeline.initial_model(b, work / "model_init", args.seed)
    if not b.max_new_tokens:
        b.max_new_tokens = pipeline.response_limit(model0, {(c, p): v for c, d in data.items() for p, v in d.items()})
        say(f"   agent response limit: {b.max_new_tokens} tokens (the longest demonstrated response + 25 %)")
    trained, folders = {}, {c: work / f"epl_{c.replace('+', '_')}" for c in args.curricula}
    for c in args.curricula:
        say(f"2/4 EPL, curriculum {c}: " + ("one epoch of the pool, then " if "env_anc" in c else "")
            + f"{b.train_steps} steps on the demonstrations (budget {b.train_budget_s:.0f} s)")
        trained[c] = r = pipeline.epl(b, model0, c, lambda c=c: data[c], folders[c], args.seed)
        say(f"   loss {r['first_loss']:.3f} -> {r['final_loss']:.3f} in {r['steps']} steps "
            f"({r['seconds']:.0f} s, {r['samples_per_second']:.1f} samples/s)")

    models = {"untrained": str(model0), **{f"EPL ({c})": str(folders[c]) for c in args.curricula}}
    ppo_rows = []
    if b.ppo_iterations:
        first = args.curricula[0]
        say(f"3/4 PPO from EPL ({first}): {b.ppo_iterations} iterations of {b.ppo_episodes} episodes "
            f"over 2 namespaces, cycling the {b.train_episodes} demonstrated episodes")
        actor, ppo_rows = pipeline.ppo(b, folders[first], work / "ppo", args.seed)
        models[f"EPL ({first}) + RL"] = str(actor)
        curve = " ".join(f"{r['success']:.2f}" for r in ppo_rows)
        say(f"   rollout success by iteration: {curve} (curves in {work / 'ppo' / 'curves.png'})")

    say(f"4/4 evaluating through the harness ({b.namespaces} graphs each): {b.seen_episodes} of the demonstrated "
        f"(seen) {b.subset} episodes, then {b.eval_episodes} held-out evaluation episodes of "
        + ", ".join(b.eval_subsets))
    final = list(models)[-1]
    results = {name: pipeline.seen_and_heldout(b, path, work / "eval" / f"model{i}", f"/demo_m{i}",
                                               lambda line: say("   " + line), gif=args.gif if name == final else 0)
               for i, (name, path) in enumerate(models.items())}
    columns = ([("seen", b.subset, f"demonstrated {b.subset}")] if b.seen_episodes else []) + \
        [("eval", s, f"held-out {s}") for s in b.eval_subsets if b.eval_episodes]
    rows = [[name] + [f"{r[k]['subsets'][s]['success']}/{r[k]['subsets'][s]['episodes']} "
                      f"({r[k]['subsets'][s]['mean_return']:+.1f})" for k, s, _ in columns]
            for name, r in results.items()]
    if b.eval_episodes:
        (work / "table.md").write_text(main_table({n: r["eval"] for n, r in results.items()}))
    data_out = {"collect": collected, "epl": trained, "ppo": ppo_rows, "eval": results,
                "wall_s": time.monotonic() - start, "workdir": str(work)}
    (work / "results.json").write_text(json.dumps(data_out, indent=2, default=str) + "\n")
    report(f"ERA demo ({b.suite} level, {data_out['wall_s'] / 60:.1f} min). Success (mean return) on the "
           f"demonstrated training episodes and on held-out evaluation episodes. Run folder {work}: results.json, "
           f"table.md, epl_*/loss.png, ppo/curves.png and metrics.csv, eval/model*/*/episodes.jsonl"
           + (", eval/model*/*/gifs/" if args.gif else ""), ["agent"] + [c[2] for c in columns], rows, data_out, args.json)
    return 0


def register(subparsers) -> None:
    from trainer.epl import CURRICULA
    from trainer.pipeline import Budgets
    from trainer.run_config import add_config_flags

    p = add_report_command(subparsers, "demo", run, "the main job end to end on the embedded default (make demo)",
                           __doc__, "collect, epl{curriculum: {first_loss, final_loss, steps, seconds}}, "
                           "ppo[metrics rows], eval{agent: {seen, eval: era eval result}}, wall_s, workdir.")
    p.add_argument("--curricula", nargs="+", default=["env_anc+traj_aug"],
                   choices=[c for c in CURRICULA if not c.startswith("ext_know")],
                   help="EPL curricula to compare, each training its own copy of the model; PPO starts from the "
                        "first. The default is ERA's: environment-anchored, then trajectory-augmented priors (the "
                        "ext_know ones need a QA file: era train epl --external)")
    p.add_argument("--model", default="", help="start from this Qwen2.5-VL folder instead of a fresh tiny model")
    p.add_argument("--gif", type=int, default=1, help="GIFs of the last model's first N episodes of each evaluation")
    p.add_argument("--seed", type=int, default=0, help="model init, data order and rollout seed")
    p.add_argument("--workdir", help="where bags, models and results go (default runs/demo_<time>); an "
                   "interrupted demo given the same folder goes on from its last finished stage")
    add_config_flags(p, Budgets)
