"""`era demo` (what `make demo` runs): the ERA pipeline end to end on the CPU, with nothing downloaded.

1. collect scripted demonstrations through the ROS graph into a bag (sim + expert + reward + recorder);
2. build the tiny Qwen2.5-VL-architecture model offline and run Embodied Prior Learning on the raw
   trajectories read back from that bag (the defaults fit the smallest model to a few demonstrations: a
   random initialisation can memorise those layouts on a CPU, not yet generalise to new ones);
3. run the untrained and the EPL-trained model as the agent node through the graph, on the demonstrated
   (seen) training episodes and on held-out evaluation episodes, and print the success table.
Every budget is a flag; docs/results.md has the measured length of a default run.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from era_ros.cli.report import add_report_command, report


def run(args) -> int:
    args.seen_episodes = min(args.seen_episodes, args.train_episodes)  # only demonstrated episodes are "seen"
    from agent_node.tiny_model import init_tiny_model
    from trainer.collect import collect
    from trainer.datasets import build_prior, load_episodes
    from trainer.epl import EPLConfig, train
    from trainer.evaluate import evaluate
    from transformers import AutoTokenizer

    work = Path(args.workdir or f"runs/demo_{time.strftime('%Y%m%d_%H%M%S')}")
    work.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    say = lambda text: print(f"[demo {time.monotonic() - start:5.0f} s] {text}", flush=True)  # noqa: E731

    say(f"1/3 collecting {args.train_episodes} expert demonstrations ({args.suite}/{args.subset}, train split)")
    collected = collect(args.suite, [args.subset], args.train_episodes, "train", work / "demos", args.image_size,
                        namespace="/demo_collect", progress=lambda _: None)
    episodes = load_episodes([work / "demos"])
    data = {p: build_prior(p, episodes) for p in args.priors}
    say(f"   {len(episodes)} episodes -> " + ", ".join(f"{len(v)} {k} samples" for k, v in data.items()))

    model0 = init_tiny_model(work / "model_init", size=args.size, image_size=args.image_size, seed=args.seed)
    if not args.max_new_tokens:  # a limit below the demonstrated responses makes every first turn fail
        tokenizer = AutoTokenizer.from_pretrained(model0)
        longest = max(len(tokenizer(s.response)["input_ids"]) for samples in data.values() for s in samples)
        args.max_new_tokens = longest + longest // 4
        say(f"   agent response limit: {args.max_new_tokens} tokens (the longest demonstrated response is {longest})")
    trained = {}
    for prior in args.priors:
        say(f"2/3 EPL on the {prior} prior: {args.train_steps} steps (budget {args.train_budget_s:.0f} s)")
        cfg = EPLConfig(model=str(model0), out=str(work / f"epl_{prior}"), curriculum=prior, lr=args.lr,
                        batch_size=args.batch_size, max_steps=args.train_steps, time_budget_s=args.train_budget_s,
                        seed=args.seed, save_interval=0)
        result = train(cfg, {prior: data[prior]})
        trained[prior] = result
        say(f"   loss {result.first_loss:.3f} -> {result.final_loss:.3f} in {result.steps} steps "
            f"({result.seconds:.0f} s, {result.samples_per_second:.1f} samples/s)")

    say(f"3/3 evaluating through the graph: {args.seen_episodes} of the demonstrated (seen) {args.subset} episodes, "
        f"then {args.eval_episodes} evaluation episodes of " + ", ".join(args.eval_subsets))
    models = {"untrained": str(model0), **{f"EPL ({p})": str(work / f"epl_{p}") for p in args.priors}}
    results = {}
    for i, (name, path) in enumerate(models.items()):
        runs = {}
        if args.seen_episodes:
            runs["seen"] = evaluate(path, args.suite, [args.subset], args.seen_episodes, args.image_size,
                                    namespace=f"/demo_seen{i}", max_new_tokens=args.max_new_tokens, split="train",
                                    progress=lambda line: say("   " + line), workdir=work / f"seen{i}")
        if args.eval_episodes:
            runs["eval"] = evaluate(path, args.suite, args.eval_subsets, args.eval_episodes, args.image_size,
                                    namespace=f"/demo_eval{i}", max_new_tokens=args.max_new_tokens,
                                    progress=lambda line: say("   " + line), workdir=work / f"eval{i}")
        results[name] = runs
    columns = ([("seen", args.subset, f"demonstrated {args.subset}")] if args.seen_episodes else []) + \
        [("eval", s, s) for s in args.eval_subsets if args.eval_episodes]
    rows = [[name] + [f"{r[k]['subsets'][s]['success']}/{r[k]['subsets'][s]['episodes']} "
                      f"({r[k]['subsets'][s]['mean_return']:+.1f})" for k, s, _ in columns]
            for name, r in results.items()]
    data_out = {"collect": collected, "epl": {p: {"first_loss": r.first_loss, "final_loss": r.final_loss,
                                                 "steps": r.steps, "seconds": r.seconds} for p, r in trained.items()},
                "eval": results, "wall_s": time.monotonic() - start, "workdir": str(work)}
    (work / "results.json").write_text(json.dumps(data_out, indent=2, default=str) + "\n")
    report(f"ERA demo ({args.suite} level, {data_out['wall_s'] / 60:.1f} min; results in {work}). Success "
           f"(mean return) on the demonstrated training episodes and on held-out evaluation episodes",
           ["agent"] + [c[2] for c in columns], rows, data_out, args.json)
    return 0


def register(subparsers) -> None:
    p = add_report_command(subparsers, "demo", run, "the main job end to end on the embedded default (make demo)",
                           __doc__, "collect, epl{prior: {first_loss, final_loss, steps, seconds}}, "
                           "eval{agent: {seen, eval: era eval result}}, wall_s, workdir.")
    p.add_argument("--suite", choices=["low", "high"], default="low", help="task level")
    p.add_argument("--subset", default="base", help="subset to train and evaluate on")
    p.add_argument("--priors", nargs="+", default=["raw"], choices=["raw", "traj_aug"],
                   help="EPL runs to compare (each trains its own copy of the model)")
    p.add_argument("--train-episodes", type=int, default=10,
                   help="expert demonstrations to collect (few, so the tiny model can fit every one of them)")
    p.add_argument("--seen-episodes", type=int, default=10,
                   help="demonstrated training episodes replayed per agent (the layouts EPL saw; 0: skip)")
    p.add_argument("--eval-episodes", type=int, default=10, help="held-out evaluation episodes per agent and subset")
    p.add_argument("--eval-subsets", nargs="+", default=["base"],
                   help="subsets of the held-out evaluation (base is seen in training; the others test generalisation)")
    p.add_argument("--size", default="xs", help="tiny model size preset (xs, s, m); the smallest trains fastest")
    p.add_argument("--image-size", type=int, default=112, help="camera and model image side in pixels")
    p.add_argument("--train-steps", type=int, default=1000,
                   help="EPL optimizer steps per run (full cosine schedule); enough passes over the default demonstrations to fit them")
    p.add_argument("--train-budget-s", type=float, default=540.0, help="stop EPL early after this many seconds")
    p.add_argument("--batch-size", type=int, default=16, help="EPL batch size")
    p.add_argument("--lr", type=float, default=3e-3,
                   help="EPL peak learning rate (lower rates had not taught the random tiny model to copy numbers "
                        "in the runs of docs/results.md)")
    p.add_argument("--max-new-tokens", type=int, default=0,
                   help="agent response length limit (0: the longest demonstrated response + 25 %%, so no "
                        "demonstrated turn is cut off before its action)")
    p.add_argument("--seed", type=int, default=0, help="model init and data order seed")
    p.add_argument("--workdir", help="where bags, models and results go (default runs/demo_<time>)")
