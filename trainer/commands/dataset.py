"""`era dataset stats`: the paper's Table "dataset statistics" (#Traj, #Samples, average response tokens
per prior and dataset) for the priors our bags and local external files yield; `era dataset build`: the
same priors written to a sample file that `era train epl --data` reads.

Token lengths are counted with the tokenizer of a model folder (--model), which is what the paper's
figures mean; without one an approximate count (words and punctuation marks) is used, and the header says
which.
"""
from __future__ import annotations

import sys
from collections.abc import Callable

from era_ros.agent_framework.context import approximate_token_count
from era_ros.contract.messages import HIGH, LOW
from era_ros.errors import InputError
from era_ros.report import add_report_command, report
from trainer.epl.datasets import PRIORS, add_pool_flags, build_prior, load_episodes, pool_config
from trainer.epl.priors.env_anchored import SUBTYPES, PlanFileError
from trainer.epl.priors.external import OPENO1, SPACETHINKER, ExternalDataError
from trainer.run.config import comma_tuple
from trainer.epl.sample import ENV_ANCHORED, EXTERNAL, RAW, TRAJ_AUG, Sample, write_samples

DOMAINS = {HIGH: "high (EB-ALFRED)", LOW: "low (EB-Manipulation)"}
PRIOR_NAMES = {RAW: "Raw", TRAJ_AUG: "Traj-Aug", ENV_ANCHORED: "Env-Anc", EXTERNAL: "Ext-Know"}
DATASET_NAMES = {"": "--", "masked_action_modeling": "Masked Action Modeling",
                 "action_sequence_reordering": "Action Seq. Reordering",
                 "action_id_lookup": "Action ID Lookup (ours)", "absolute_grounding": "Absolute Grounding",
                 "relative_grounding": "Relative Grounding", "combined_grounding": "Comb. Grounding",
                 OPENO1: "OpenO1-SFT", SPACETHINKER: "SpaceThinker"}
assert set(DATASET_NAMES) >= {s for subtypes in SUBTYPES.values() for s in subtypes}


def token_counter(model: str | None) -> tuple[Callable[[str], int], str]:
    if not model:
        return approximate_token_count, "approximate (words and punctuation marks)"
    from transformers import AutoTokenizer

    tokenizer = AutoTokenizer.from_pretrained(model)
    return (lambda text: len(tokenizer(text, add_special_tokens=False)["input_ids"])), f"tokenizer of {model}"


def statistics(samples: list[Sample], count_tokens: Callable[[str], int]) -> list[dict]:
    """One row per (level, prior, dataset), in the paper's order: high before low, priors as in PRIORS."""
    groups: dict[tuple[str, str, str], list[Sample]] = {}
    for s in samples:
        groups.setdefault((s.level, s.prior, s.subtype), []).append(s)
    order = {p: i for i, p in enumerate(PRIORS)}
    datasets = list(DATASET_NAMES)
    rows = []
    for (level, prior, subtype), group in sorted(groups.items(), key=lambda kv: (
            kv[0][0] != HIGH, order[kv[0][1]], datasets.index(kv[0][2]) if kv[0][2] in datasets else len(datasets))):
        trajectories = len({s.episode_id for s in group}) if prior in (RAW, TRAJ_AUG) else None
        rows.append({"level": level, "prior": prior, "dataset": subtype, "traj": trajectories, "samples": len(group),
                     "avg_tokens": sum(count_tokens(s.response) for s in group) / len(group)})
    return rows


def build_priors(args, priors) -> tuple[int, dict[str, list[Sample]], list[str]]:
    """(episodes read, {prior: samples}, what went wrong) for the bags, plan and external files of args."""
    errors: list[str] = []
    episodes = load_episodes(args.bags, errors)
    data = {}
    config = pool_config(args.id_lookups, args.renumbered_copies, args.skill_list)
    for name in priors:
        try:
            data[name] = build_prior(name, episodes, external=args.external or (), plans=args.plans or (),
                                     config=config, errors=errors)
        except (ExternalDataError, PlanFileError) as exc:
            errors.append(str(exc))
    if not episodes and args.bags:   # nothing to build from: the user's paths are wrong
        raise InputError("no episode could be read from " + ", ".join(args.bags) + (f": {errors[0]}" if errors else ""))
    for e in errors:
        print(f"warning: {e}", file=sys.stderr)
    return len(episodes), data, errors


def run_stats(args) -> int:
    count_tokens, how = token_counter(args.model)
    n_episodes, data, errors = build_priors(args, PRIORS)
    samples = [s for prior in data.values() for s in prior]
    rows = statistics(samples, count_tokens)
    table = [(DOMAINS.get(r["level"], r["level"]), PRIOR_NAMES[r["prior"]], DATASET_NAMES.get(r["dataset"], r["dataset"]),
              "--" if r["traj"] is None else r["traj"], r["samples"], f"{r['avg_tokens']:.1f}") for r in rows]
    report(f"Embodied prior datasets from {n_episodes} episodes; tokens: {how}",
           ["Domain", "Prior", "Dataset", "#Traj", "#Samples", "Avg. Token Len."], table,
           {"tokens": how, "episodes": n_episodes, "rows": rows, "errors": errors}, args.json)
    return 0 if samples else 1


def run_build(args) -> int:
    unknown = [p for p in args.priors if p not in PRIORS]
    if unknown:
        print(f"era dataset build: error: unknown prior {unknown[0]!r} (one of {', '.join(PRIORS)})", file=sys.stderr)
        return 2
    n_episodes, data, errors = build_priors(args, args.priors)
    count = write_samples(args.output, data)
    report(f"{count} samples from {n_episodes} episodes -> {args.output}", ["prior", "samples"],
           [[p, len(v)] for p, v in data.items()], {"output": args.output, "episodes": n_episodes,
                                                    "samples": {p: len(v) for p, v in data.items()}, "errors": errors},
           args.json)
    return 0 if count else 1


def register(subparsers) -> None:
    p = subparsers.add_parser("dataset", help="the embodied prior datasets built from bags")
    sub = p.add_subparsers(dest="dataset_command", metavar="SUBCOMMAND", required=True)
    s = add_report_command(sub, "stats", run_stats, "the paper's Table 'dataset statistics' for our data",
                           __doc__, "tokens, episodes, rows[{level, prior, dataset, traj, samples, avg_tokens}], errors.")
    s.add_argument("bags", nargs="+", help="bag folders, or folders holding bags")
    s.add_argument("--external", nargs="+", metavar="FILE",
                   help="local OpenO1-SFT / SpaceThinker files (JSONL, or parquet with pyarrow)")
    s.add_argument("--plans", nargs="+", metavar="FILE", help="`era sim plans` JSONL files (high-level "
                   "environment-anchored prior)")
    s.add_argument("--model", help="model folder whose tokenizer counts the tokens (default: approximate count)")
    add_pool_flags(s)
    b = add_report_command(sub, "build", run_build, "write prior samples to a file for `era train epl --data`",
                           __doc__, "output, episodes, samples{prior: count}, errors.")
    b.add_argument("bags", nargs="+", help="bag folders, or folders holding bags")
    b.add_argument("-o", "--output", required=True, help="sample file to write (JSON lines, images as PNG)")
    b.add_argument("--priors", type=comma_tuple(str), default=PRIORS, help=f"comma-separated, of {', '.join(PRIORS)}")
    b.add_argument("--external", nargs="+", metavar="FILE", help="local OpenO1-SFT / SpaceThinker files")
    b.add_argument("--plans", nargs="+", metavar="FILE", help="`era sim plans` JSONL files")
    add_pool_flags(b)
