"""One entry to the prior datasets: ``build_prior(name, episodes)`` for every source of the paper's Table
"dataset statistics", whatever the curriculum does with them later (the EPL trainer picks names and
order; this module only knows how each is made)."""
from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

from era_ros.agent_framework.context import ContextConfig
from era_ros.agent_framework.prompts import SKILL_LISTS
from era_ros.bags.reader import Episode, find_bags, read_bags
from trainer.epl.curriculum import resolve_curriculum
from trainer.epl.priors.env_anchored import EnvAnchoredConfig, build_env_anchored, load_plans
from trainer.epl.priors.external import ExternalConfig, load_external
from trainer.epl.priors.raw import TrajectoryConfig, build_raw
from trainer.epl.priors.traj_aug import Annotator, build_traj_aug
from trainer.epl.sample import ENV_ANCHORED, EXTERNAL, RAW, TRAJ_AUG, Sample

PRIORS = (RAW, TRAJ_AUG, ENV_ANCHORED, EXTERNAL)


@dataclass
class DatasetConfig:
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig, metadata={
        "help": "raw and trajectory-augmented priors: which episodes, and the agent's context settings"})
    env_anchored: EnvAnchoredConfig = field(default_factory=EnvAnchoredConfig, metadata={
        "help": "environment-anchored priors: masking, shuffling and grounding options"})
    external: ExternalConfig = field(default_factory=ExternalConfig, metadata={
        "help": "external-knowledge priors: how many rows of each local file"})


def add_pool_flags(parser) -> None:
    """The sample options of ours (not the paper's) that `era dataset` and `era train epl --bags` share,
    with the help of the config fields they set; read back by ``pool_config``."""
    helps = {f.name: f.metadata["help"] for cls in (EnvAnchoredConfig, TrajectoryConfig, ContextConfig)
             for f in fields(cls)}
    parser.add_argument("--id-lookups", type=int, default=0, metavar="N", help=helps["id_lookups_per_plan"])
    parser.add_argument("--renumbered-copies", type=int, default=0, metavar="N", help=helps["renumbered_copies"])
    parser.add_argument("--skill-list", choices=SKILL_LISTS, default="paper", help=helps["skill_list"] + " (the "
                        "agent then runs with -p context.skill_list:=STYLE)")


def pool_config(id_lookups: int = 0, renumbered_copies: int = 0, skill_list: str = "paper") -> DatasetConfig:
    """The dataset settings of ``add_pool_flags``' flags, everything else at its default."""
    return DatasetConfig(trajectory=TrajectoryConfig(renumbered_copies=renumbered_copies,
                                                     context=ContextConfig(skill_list=skill_list)),
                         env_anchored=EnvAnchoredConfig(id_lookups_per_plan=id_lookups))


def load_episodes(paths: Iterable[str | Path], errors: list[str] | None = None) -> list[Episode]:
    """Episodes of bags given as bag folders or folders holding bags; unreadable bags go to ``errors``."""
    bags = [bag for p in paths for bag in (find_bags(p) or [Path(p)])]
    return list(read_bags(bags, errors))


def build_prior(name: str, episodes: Iterable[Episode] = (), *, external: Sequence[str | Path] = (),
                plans: Sequence[str | Path] = (), config: DatasetConfig | None = None,
                annotator: Annotator | None = None, errors: list[str] | None = None) -> list[Sample]:
    """The samples of prior ``name`` (one of PRIORS). Episodes feed the first three; ``plans`` lists plan
    files (`era sim plans`) of the environment-anchored prior, ``external`` the local files of the
    external-knowledge prior. ``annotator`` replaces the rule-based one of the trajectory-augmented prior;
    skipped external rows are reported to ``errors``."""
    config = config or DatasetConfig()
    if name == RAW:
        return build_raw(episodes, config.trajectory)
    if name == TRAJ_AUG:
        return build_traj_aug(episodes, config.trajectory, annotator)
    if name == ENV_ANCHORED:
        return build_env_anchored(episodes, config.env_anchored, load_plans(plans), config.trajectory.context.skill_list)
    if name == EXTERNAL:
        return load_external(external, config.external, errors)
    raise ValueError(f"unknown prior {name!r} (one of {', '.join(PRIORS)})")


def samples_from_bags(bags: list[str], external: list[str], curriculum: str, plans: list[str] = (),
                      id_lookups: int = 0, renumbered_copies: int = 0, skill_list: str = "paper") -> dict:
    """{prior: [Sample]} for every prior the curriculum's stages use, built from recorded episodes."""
    errors: list[str] = []
    episodes = load_episodes(bags, errors)
    for e in errors:
        print(f"warning: {e}", file=sys.stderr)
    priors = {p for stage in resolve_curriculum(curriculum) for p in stage.priors}
    config = pool_config(id_lookups, renumbered_copies, skill_list)
    return {p: build_prior(p, episodes, external=external, plans=plans, config=config) for p in sorted(priors)}
