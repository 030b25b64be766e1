"""`era demo`'s run of the pipeline (trainer.pipeline.stages), end to end on the CPU with nothing downloaded:

1. scripted demonstrations through the ROS graph into a bag (sim + expert + reward + recorder);
2. Embodied Prior Learning of each curriculum, ERA's by default: the environment-anchored priors from a
   pool of fresh scenes (or task plans), then the trajectory-augmented priors built from that bag;
3. online RL: turn-level PPO from the first curriculum's EPL model, the trainer acting in two namespaces
   over DDS, on the demonstrated training episodes;
4. the untrained, EPL-only and EPL+RL models each run as the agent node through the evaluation harness,
   on the demonstrated (seen) training episodes and on held-out evaluation episodes.
Every stage is kept in the run folder, so an interrupted demo given the same folder goes on from its last
finished stage.
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from trainer.evaluation.harness import main_table
from trainer.pipeline import stages as pipeline


def run_demo(b: pipeline.Budgets, work: Path, curricula: Sequence[str], model: str, seed: int, gif: int,
             say: Callable[[str], None]) -> tuple[dict, list[str], list[list[str]]]:
    """The demo's results (also written to work/results.json, and the held-out table to work/table.md),
    the success table's column names and its rows, one per model: "successes/episodes (mean return)"."""
    start = time.monotonic()
    if model:   # a broken folder is named before minutes of collection
        from agent_node.hf_backend import check_checkpoint

        check_checkpoint(model)
    say(f"1/4 collecting {b.train_episodes} expert demonstrations ({b.suite}/{b.subset}, train split)")
    collected = pipeline.collect_demonstrations(b, work / "demos", namespace="/demo_collect")
    if any("env_anc" in c for c in curricula):
        say(f"   and the environment-anchored pool: {10 * b.train_episodes} fresh "
            + ("scenes" if b.suite == "low" else "task plans") + " of later training episodes")
    data = {c: pipeline.curriculum_samples(b, work, c, "/demo_scenes") for c in curricula}
    for c, samples in data.items():
        say(f"   {c}: " + ", ".join(f"{len(v)} {k} samples" for k, v in samples.items()))

    model0 = Path(model) if model else pipeline.initial_model(b, work / "model_init", seed)
    if not b.max_new_tokens:
        b.max_new_tokens = pipeline.response_limit(model0, {(c, p): v for c, d in data.items() for p, v in d.items()})
        say(f"   agent response limit: {b.max_new_tokens} tokens (the longest demonstrated response + 25 %)")
    trained, folders = {}, {c: work / f"epl_{c.replace('+', '_')}" for c in curricula}
    for c in curricula:
        say(f"2/4 EPL, curriculum {c}: " + ("one epoch of the pool, then " if "env_anc" in c else "")
            + f"{b.train_steps} steps on the demonstrations (budget {b.train_budget_s:.0f} s)")
        trained[c] = r = pipeline.epl(b, model0, c, lambda c=c: data[c], folders[c], seed)
        say(f"   loss {r['first_loss']:.3f} -> {r['final_loss']:.3f} in {r['steps']} steps "
            f"({r['seconds']:.0f} s, {r['samples_per_second']:.1f} samples/s)")

    models = {"untrained": str(model0), **{f"EPL ({c})": str(folders[c]) for c in curricula}}
    ppo_rows = []
    if b.ppo_iterations:
        first = curricula[0]
        say(f"3/4 PPO from EPL ({first}): {b.ppo_iterations} iterations of {b.ppo_episodes} episodes "
            f"over 2 namespaces, cycling the {b.train_episodes} demonstrated episodes")
        actor, ppo_rows = pipeline.ppo(b, folders[first], work / "ppo", seed)
        models[f"EPL ({first}) + RL"] = str(actor)
        curve = " ".join(f"{r['success']:.2f}" for r in ppo_rows)
        say(f"   rollout success by iteration: {curve} (curves in {work / 'ppo' / 'curves.png'})")

    say(f"4/4 evaluating through the harness ({b.namespaces} graphs each): {b.seen_episodes} of the demonstrated "
        f"(seen) {b.subset} episodes, then {b.eval_episodes} held-out evaluation episodes of "
        + ", ".join(b.eval_subsets))
    final = list(models)[-1]
    results = {name: pipeline.seen_and_heldout(b, path, work / "eval" / f"model{i}", f"/demo_m{i}",
                                               lambda line: say("   " + line), gif=gif if name == final else 0)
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
    return data_out, [c[2] for c in columns], rows
