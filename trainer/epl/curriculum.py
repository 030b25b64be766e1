"""EPL curricula: an ordered list of stages, each a set of priors trained together for some epochs.

The seed's appendix "EPL Training Design Details" trains the environment-anchored or external-knowledge
priors first, for one epoch, then the raw or augmented trajectories for two; the paper's ablation table
names six such configurations. Each stage is a fine-tuning run of its own (trainer.epl.sft).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from era_ros.errors import InputError
from trainer.epl.sample import ENV_ANCHORED, EXTERNAL, RAW, READING, TRAJ_AUG


@dataclass(frozen=True)
class Stage:
    priors: tuple[str, ...]  # trained together, shuffled as one dataset
    epochs: int


# The six EPL configurations of the paper's Table "Ablation results on different prior datasets", named
# after the priors in training order (appendix "EPL Training Design Details").
CURRICULA: dict[str, tuple[Stage, ...]] = {
    "raw": (Stage((RAW,), 2),),                                          # Raw Trajectory (baseline)
    "traj_aug": (Stage((TRAJ_AUG,), 2),),                                # + Traj-Aug
    "env_anc+raw": (Stage((ENV_ANCHORED,), 1), Stage((RAW,), 2)),        # + Env-Anc
    "ext_know+raw": (Stage((EXTERNAL,), 1), Stage((RAW,), 2)),           # + Ext-Know
    "env_anc+traj_aug": (Stage((ENV_ANCHORED,), 1), Stage((TRAJ_AUG,), 2)),  # + Traj-Aug + Env-Anc
    "ext_know+traj_aug": (Stage((EXTERNAL,), 1), Stage((TRAJ_AUG,), 2)),     # + Traj-Aug + Ext-Know
}
# Not EPL: the tiny model's reading pretraining (trainer.epl.reading), run by the same loop before EPL.
PRETRAINING: dict[str, tuple[Stage, ...]] = {"reading": (Stage((READING,), 1),)}


def resolve_curriculum(name: str, epochs: Sequence[int] = ()) -> tuple[Stage, ...]:
    known = {**CURRICULA, **PRETRAINING}
    if name not in known:
        raise InputError(f"unknown curriculum {name!r}; choose one of {', '.join(known)}")
    stages = known[name]
    if not epochs:
        return stages
    if len(epochs) != len(stages):
        raise InputError(f"curriculum {name!r} has {len(stages)} stage(s) but {len(epochs)} epoch counts were given")
    return tuple(Stage(s.priors, int(e)) for s, e in zip(stages, epochs))
