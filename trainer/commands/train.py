"""`era train epl`: Embodied Prior Learning from recorded bags (or a file of samples).

With `--bags`, the priors the curriculum needs are built from the recorded episodes (trainer.epl.datasets);
a `--data` file holds samples of any priors, as `era dataset build` writes them (JSON lines). Every
EPLConfig field is a flag (`--micro-batch-size`, `--no-freeze-vision`, ...) and a key of the YAML file
`--config` reads (trainer.run.config). Under torchrun the same
command runs data-parallel: `torchrun --nproc_per_node 2 --no-python era train epl ...` (or
`torchrun --nproc_per_node 2 -m trainer.commands.train ...` without the `era` entry point).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

from era_ros.offline import stay_offline
from era_ros.report import add_report_command, at_least
from trainer.run.config import add_config_flags, config_from_args

RESULT_KEYS = "steps, samples, seconds, first_loss, final_loss, world_size, out, stopped_early, samples_per_second."


def register(subparsers) -> None:
    # Heavy imports (torch, transformers) wait for the command itself: every `era` call loads all verbs.
    p = subparsers.add_parser("train", help="train the policy: EPL (supervised fine-tuning on prior data)")
    sub = p.add_subparsers(dest="train_command", metavar="STAGE", required=True)
    add_epl_parser(sub)
    add_reading_parser(sub)
    add_ppo_parser(sub)


def add_epl_parser(subparsers) -> argparse.ArgumentParser:
    from trainer.epl.datasets import add_pool_flags
    from trainer.epl.config import EPLConfig

    p = add_report_command(subparsers, "epl", _epl, "Embodied Prior Learning: staged SFT with loss on response "
                           "tokens only", __doc__, RESULT_KEYS, argparse.ArgumentDefaultsHelpFormatter)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--bags", nargs="+", help="bag folders (or folders holding bags) recorded by era collect: "
                        "the priors the curriculum needs are built from them")
    source.add_argument("--data", help="sample file written by `era dataset build` (JSON lines; priors: raw, "
                        "traj_aug, env_anchored, external)")
    p.add_argument("--external", nargs="*", default=[], help="local OpenO1-SFT / SpaceThinker JSONL or parquet "
                   "files for the external-knowledge prior (with --bags)")
    p.add_argument("--plans", nargs="*", default=[], help="`era sim plans` JSONL files: more task plans for the "
                   "high-level environment-anchored prior (with --bags)")
    add_pool_flags(p)   # with --bags
    add_config_flags(p, EPLConfig)
    p.set_defaults(corpus=None)
    return p


def add_reading_parser(subparsers) -> argparse.ArgumentParser:
    from trainer.epl.config import EPLConfig
    from trainer.epl.reading import DEFAULT_KINDS, KINDS

    p = add_report_command(subparsers, "reading", _epl, "reading pretraining of the tiny model before EPL "
                           "(trainer.epl.reading)", "Train on the synthetic reading corpus of trainer.epl.reading (responses "
                           "that copy from the prompt), the stand-in for a real VLM's language pretraining. Takes "
                           "every `era train epl` flag; the curriculum is 'reading'.", RESULT_KEYS,
                           argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--samples", type=at_least(1), default=16000, help="corpus size (one epoch unless --max-steps)")
    p.add_argument("--corpus-seed", type=int, default=0, help="seed of the corpus")
    p.add_argument("--kinds", default=",".join(DEFAULT_KINDS), help="comma-separated sample kinds, from "
                   f"{', '.join(KINDS)}; 'line' (one line of distinct words to repeat) is the warm-up that "
                   "makes the copy learnable, run first on its own (docs/epl.md)")
    add_config_flags(p, EPLConfig, skip=("curriculum", "epochs"))
    p.set_defaults(curriculum="reading", epochs=(), corpus="reading")
    return p


def add_ppo_parser(subparsers) -> argparse.ArgumentParser:
    from trainer.rl.config import PPOConfig, PRESETS

    p = add_report_command(subparsers, "ppo", _ppo, "online RL: turn-level PPO over the ROS graph (trainer.rl.ppo)",
                           "Starts --envs namespaces (sim + reward node each), plays their episodes with the "
                           "policy in this process, and updates actor and critic from the EPL checkpoint "
                           "--model. Settings come from the defaults, then --preset, then --config FILE, then "
                           "the flags typed.",
                           "iterations[] rows of OUT/metrics.csv.", argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--preset", choices=sorted(PRESETS), help="learning rates and schedule of a model family: "
                   + "; ".join(f"{name}: {values}" for name, values in sorted(PRESETS.items())))
    add_config_flags(p, PPOConfig)
    return p


def _ppo(args) -> int:
    from transformers.utils.logging import disable_progress_bar

    from trainer.rl.config import PPOConfig, PRESETS
    from trainer.rl.ppo import train

    disable_progress_bar()
    rows = train(config_from_args(PPOConfig, args, PRESETS.get(args.preset)))
    if args.json:
        print(json.dumps({"iterations": rows}))
    return 0


def _epl(args) -> int:
    from transformers.utils.logging import disable_progress_bar

    from trainer.epl.datasets import samples_from_bags
    from trainer.epl.priors.env_anchored import PlanFileError
    from trainer.epl.config import EPLConfig
    from trainer.epl.sft import train
    from trainer.epl.sample import SampleFileError, read_samples

    disable_progress_bar()  # transformers' own bars (loading, saving shards) would interleave with ours

    cfg = config_from_args(EPLConfig, args)
    if args.corpus == "reading":
        from trainer.epl.reading import reading_samples
        from trainer.epl.sample import READING

        try:
            data = {READING: reading_samples(args.samples, args.corpus_seed, tuple(args.kinds.split(",")))}
        except ValueError as exc:
            print(f"era train reading: error: {exc}", file=sys.stderr)
            return 2
    else:
        try:
            data = read_samples(args.data) if args.data else samples_from_bags(
                args.bags, args.external, cfg.curriculum, args.plans, args.id_lookups, args.renumbered_copies,
                args.skill_list)
        except (PlanFileError, SampleFileError) as exc:
            print(f"era train epl: error: {exc}", file=sys.stderr)
            return 2
    result = train(cfg, data)
    if int(os.environ.get("RANK", "0")) != 0:
        return 0
    print(f"EPL done: {result.steps} steps, {result.samples} samples in {result.seconds:.1f} s = "
          f"{result.samples_per_second:.2f} samples/s on {result.world_size} process(es) ({result.strategy}, "
          f"{result.param_bytes / 2 ** 20:.1f} MiB of parameters on rank 0); loss "
          f"{result.first_loss:.4f} -> {result.final_loss:.4f}; model in {result.out}"
          + (" (time budget reached)" if result.stopped_early else ""))
    if args.json:
        print(json.dumps({**dataclasses.asdict(result), "samples_per_second": result.samples_per_second}))
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m trainer.commands.train ARGS` = `era train epl ARGS` (for torchrun -m)."""
    stay_offline()
    parser = argparse.ArgumentParser(prog="era train")
    args = add_epl_parser(parser.add_subparsers(dest="train_command")).parse_args(
        sys.argv[1:] if argv is None else argv)
    return _epl(args)


if __name__ == "__main__":
    sys.exit(main())
