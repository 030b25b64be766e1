"""The ERA pipeline's stages as `era demo` and `era experiment` run them: demonstrations through the graph,
EPL, PPO from the EPL model, and the seen / held-out evaluation. Each stage skips itself when its output
is already on disk, so an interrupted run picks up where it stopped."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from trainer.evaluation.harness import evaluate
from trainer.run.tensorboard_log import logger_field


@dataclass
class Budgets:
    """The sizes and rates of a pipeline run; every one of them is a flag of `era demo` and `era experiment`."""
    suite: str = field(default="low", metadata={"help": "task level"})
    subset: str = field(default="base", metadata={"help": "subset the demonstrations and RL episodes come from"})
    train_episodes: int = field(default=10, metadata={"help": "expert demonstrations (training episodes 0..N-1)"})
    image_size: int = field(default=112, metadata={"help": "camera and model image side in pixels"})
    size: str = field(default="xs", metadata={"help": "tiny model size preset (xs, s, m); the smallest trains fastest"})
    train_steps: int = field(default=400, metadata={
        "help": "EPL optimizer steps on the demonstrations (full cosine schedule); a prior stage before them "
                "(env-anc, ext-know) runs its own epochs on top, so every curriculum fits its trajectories alike"})
    train_budget_s: float = field(default=600.0, metadata={"help": "stop EPL early after this many seconds"})
    batch_size: int = field(default=16, metadata={"help": "EPL batch size"})
    lr: float = field(default=3e-3, metadata={"help": "EPL peak learning rate"})
    ppo_iterations: int = field(default=4, metadata={"help": "PPO iterations after EPL (0: no online RL)"})
    ppo_episodes: int = field(default=4, metadata={"help": "rollout episodes per PPO iteration"})
    ppo_actor_lr: float = field(default=1e-5, metadata={
        "help": "PPO actor learning rate, below the embedded preset's: at that rate PPO lowered the success of "
                "a fitted EPL model (docs/results.md, \"Actor rate, temperature, whitening\")"})
    ppo_temperature: float = field(default=0.5, metadata={
        "help": "rollout sampling temperature, below 1 so that more of a small model's sampled outputs parse "
                "(docs/results.md, \"Actor rate, temperature, whitening\")"})
    seen_episodes: int = field(default=5, metadata={
        "help": "demonstrated training episodes replayed per model (the layouts EPL saw; 0: skip); 5 and 5 "
                "keep make demo inside 20 minutes, the tables in docs/results.md (\"The demo\") use 10 and 10"})
    eval_episodes: int = field(default=5, metadata={"help": "held-out evaluation episodes per model and subset"})
    eval_subsets: tuple[str, ...] = field(default=("base",), metadata={
        "help": "subsets of the held-out evaluation (base is seen in training; the others test generalisation)"})
    namespaces: int = field(default=2, metadata={"help": "graphs each evaluation runs side by side"})
    logger: str = logger_field()
    max_new_tokens: int = field(default=0, metadata={
        "help": "agent response length limit (0: the longest demonstrated response and a quarter more, so no demonstrated "
                "turn is cut off before its action)"})

    def __post_init__(self):
        self.seen_episodes = min(self.seen_episodes, self.train_episodes)   # only demonstrated episodes are "seen"


def collect_demonstrations(b: Budgets, out: Path, namespace: str = "/pipeline_collect") -> dict:
    """The expert's demonstrations of training episodes 0..N-1, recorded to the bag `out`."""
    from trainer.epl.demonstrations import collect

    done = out.with_suffix(".json")
    if not done.exists():
        done.write_text(json.dumps(collect(b.suite, [b.subset], b.train_episodes, "train", out, b.image_size,
                                           namespace=namespace, progress=lambda _: None)))
    return json.loads(done.read_text())


def env_anchored_pool(b: Budgets, work: Path, namespace: str = "/pipeline_scenes") -> tuple[list[Path], list[str]]:
    """The environment-anchored priors' own sources, 10 x the demonstrations (the paper derives them from
    the whole training set, not from the trajectories): fresh scenes at the low level (a bag of resets),
    task plans of training episodes after the demonstrated ones at the high level (`era sim plans` in its
    own process: the trainer does not import the simulator). (bags, plan files)."""
    if b.suite == "low":
        from trainer.epl.demonstrations import collect

        scenes = work / "scenes"
        if not (scenes / "metadata.yaml").exists():
            collect("low", [b.subset], 10 * b.train_episodes, "train", scenes, b.image_size, namespace=namespace,
                    first_index=b.train_episodes, progress=lambda _: None, resets_only=True)
        return [scenes], []
    plans = work / "plans.jsonl"
    if not plans.exists():
        subprocess.run([sys.executable, "-m", "era_ros.cli", "sim", "plans", "-o", str(plans), "--episodes",
                        str(10 * b.train_episodes), "--first-index", str(b.train_episodes), "--subsets", b.subset],
                       check=True, stdout=subprocess.DEVNULL)
    return [], [str(plans)]


def curriculum_samples(b: Budgets, work: Path, curriculum: str, namespace: str = "/pipeline_scenes") -> dict:
    """{prior: samples} of every stage of `curriculum`, from the demonstrations at work/demos and, for an
    environment-anchored stage, from the pool beside them (built on first use)."""
    from trainer.epl.datasets import samples_from_bags

    bags, plans = [work / "demos"], []
    if "env_anc" in curriculum:
        pool_bags, plans = env_anchored_pool(b, work, namespace)
        bags += pool_bags
    return samples_from_bags(bags, [], curriculum, plans)


def initial_model(b: Budgets, out: Path, seed: int) -> Path:
    """The fresh tiny model every run of a seed starts from, built once at `out`."""
    if not (out / "config.json").exists():
        from agent_node.tiny_model import init_tiny_model

        init_tiny_model(out, size=b.size, image_size=b.image_size, seed=seed)
    return out


def response_limit(model: Path, data: dict) -> int:
    """The longest demonstrated response + 25 %: a limit below it cuts every such turn off before its action."""
    from transformers import AutoTokenizer

    tokenizer = AutoTokenizer.from_pretrained(model)
    longest = max(len(tokenizer(s.response)["input_ids"]) for samples in data.values() for s in samples)
    return longest + longest // 4


def stage_epochs(stages: Sequence, samples: dict, batch_size: int, trajectory_steps: int) -> tuple[int, ...]:
    """Epochs of each curriculum stage: the prior stages keep theirs, the last one (the trajectories) gets
    `trajectory_steps` steps, rounded to whole epochs. One step count shared out over the stages would
    give a big prior pool most of it (1,959 grounding samples beside 56 raw ones left the raw stage 24
    of 400 steps)."""
    last = stages[-1]
    per_epoch = math.ceil(sum(len(samples[p]) for p in last.priors) / batch_size)
    return tuple(s.epochs for s in stages[:-1]) + (max(1, round(trajectory_steps / per_epoch)),)


def epl(b: Budgets, model: Path, curriculum: str, data: Callable[[], dict], out: Path, seed: int) -> dict:
    """EPL of `model` on the curriculum's priors; {first_loss, final_loss, steps, seconds}. `data` builds
    the {prior: samples} only when the run is not already on disk (reading bags takes a while)."""
    from trainer.epl.curriculum import resolve_curriculum
    from trainer.epl.config import EPLConfig
    from trainer.epl.sft import train

    done = out / "epl_result.json"
    if not done.exists():
        stages = resolve_curriculum(curriculum)
        samples = data()
        cfg = EPLConfig(model=str(model), out=str(out), curriculum=curriculum, lr=b.lr, batch_size=b.batch_size,
                        epochs=stage_epochs(stages, samples, b.batch_size, b.train_steps),
                        time_budget_s=b.train_budget_s, seed=seed, save_interval=0, logger=b.logger)
        r = train(cfg, {p: samples[p] for stage in stages for p in stage.priors})
        done.write_text(json.dumps({"first_loss": r.first_loss, "final_loss": r.final_loss, "steps": r.steps,
                                    "seconds": r.seconds, "samples_per_second": r.samples_per_second}))
    return json.loads(done.read_text())


def ppo(b: Budgets, model: Path, out: Path, seed: int, **overrides) -> tuple[Path, list[dict]]:
    """PPO from an EPL model on the demonstrated episodes, 2 namespaces; the actor's folder and the
    metrics rows. ``overrides`` are further PPOConfig fields (the reward and GAE ablations)."""
    from trainer.rl.config import PPOConfig, PRESETS
    from trainer.rl.ppo import train

    actor, done = out / "checkpoint" / "actor", out / "ppo_rows.json"
    if not done.exists():
        cfg = PPOConfig(**{**PRESETS["embedded"], "actor_lr": b.ppo_actor_lr, **overrides}, model=str(model),
                        out=str(out), suite=b.suite, subsets=(b.subset,), envs=2,
                        episodes_per_iteration=b.ppo_episodes, iterations=b.ppo_iterations,
                        train_episodes=b.train_episodes, image_size=b.image_size, max_new_tokens=b.max_new_tokens,
                        temperature=b.ppo_temperature, seed=seed, save_interval=0, record=False, progress=False,
                        logger=b.logger)
        done.write_text(json.dumps(train(cfg)))
    return actor, json.loads(done.read_text())


def seen_and_heldout(b: Budgets, model: str, out: Path, namespace: str, progress, gif: int = 0,
                     agent_params: dict | None = None) -> dict:
    """The model as the agent node on the demonstrated episodes ("seen") and the held-out ones ("eval"),
    in graphs named after `namespace` (`/demo_m0` -> /demo_m0_seen0, /demo_m0_seen1, ...)."""
    runs = {}
    for key, subsets, count, split in (("seen", [b.subset], b.seen_episodes, "train"),
                                       ("eval", list(b.eval_subsets), b.eval_episodes, "eval")):
        if not count:
            continue
        done = out / key / "result.json"
        if not done.exists():
            evaluate(model, b.suite, subsets, count, b.image_size, namespace=f"{namespace}_{key}",
                     max_new_tokens=b.max_new_tokens, split=split, namespaces=b.namespaces, progress=progress,
                     workdir=out / f"{key}_graphs", out=out / key, gif=gif, agent_params=agent_params)
        runs[key] = json.loads(done.read_text())
    return runs
