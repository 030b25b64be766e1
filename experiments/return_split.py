"""How much of a rollout's return depends on the layout, and how much on the luck of the sampled turns?

A critic sees the state, so at an episode's first turn it can know the layout and nothing else. The share
of the return's variance that lies between layouts bounds what it can explain there. The rest comes
from the turns sampled later, and every turn's advantage carries it as noise. Read from the
`episodes.jsonl` that `era train ppo` writes, over the iterations given (0-based; the first two are
both played by the unchanged initial policy):

    .venv/bin/python experiments/return_split.py RUN/episodes.jsonl [--iterations 0,1]

Prints, for success and for the return: the variance, its plain split between and within layouts
(the law of total variance), and the between-layout part with the sampling noise of the layout means
taken out (a one-way random-effects estimate, (MS_between - MS_within) / episodes per layout).
"""
from __future__ import annotations

import argparse
import json
from collections import defaultdict
from statistics import fmean, pvariance


def split(values_by_layout: dict[tuple, list[float]]) -> dict[str, float]:
    values = [v for vs in values_by_layout.values() for v in vs]
    layouts, n = len(values_by_layout), len(values)
    total = pvariance(values)
    within = sum(pvariance(vs) * len(vs) for vs in values_by_layout.values()) / n
    ms_within = within * n / (n - layouts)
    per_layout = n / layouts
    ms_between = sum(len(vs) * (fmean(vs) - fmean(values)) ** 2 for vs in values_by_layout.values()) / (layouts - 1)
    between = max(0.0, (ms_between - ms_within) / per_layout)
    return {"mean": fmean(values), "variance": total, "between": total - within, "within": within,
            "between_noise_removed": between, "share_noise_removed": between / (between + ms_within)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("episodes", help="episodes.jsonl of an `era train ppo` run")
    p.add_argument("--iterations", default="0,1", help="comma-separated iterations to pool (0-based)")
    args = p.parse_args()
    wanted = {int(i) for i in args.iterations.split(",")}
    with open(args.episodes) as f:
        episodes = [e for e in map(json.loads, f) if e["iteration"] in wanted]
    by_layout: dict[tuple, list[dict]] = defaultdict(list)
    for e in episodes:
        by_layout[(e["subset"], e["index"])].append(e)
    sizes = sorted({len(es) for es in by_layout.values()})
    print(f"{len(episodes)} episodes on {len(by_layout)} layouts, {'/'.join(map(str, sizes))} per layout")
    for key in ("success", "return"):
        s = split({k: [float(e[key]) for e in es] for k, es in by_layout.items()})
        print(f"{key}: mean {s['mean']:.3f}, variance {s['variance']:.4f} = between {s['between']:.4f} "
              f"({s['between'] / s['variance']:.0%}) + within {s['within']:.4f}; between with the noise of the "
              f"layout means removed {s['between_noise_removed']:.4f} ({s['share_noise_removed']:.0%})")
        print("  per layout: " + " ".join(f"{k[1]}:{fmean(float(e[key]) for e in es):.2f}"
                                          for k, es in sorted(by_layout.items())))


if __name__ == "__main__":
    main()
