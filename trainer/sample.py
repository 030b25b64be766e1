"""One supervised example of Embodied Prior Learning: a prompt (system, user, optional image) and the
response the model should learn to produce. Every prior dataset builds these; the EPL trainer consumes
them without knowing which prior they came from (`prior` is kept for statistics and curricula)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Prior names, as in the paper's Table "dataset statistics".
RAW = "raw"
TRAJ_AUG = "traj_aug"
ENV_ANCHORED = "env_anchored"
EXTERNAL = "external"
# Not an EPL prior: the synthetic corpus that stands in for the tiny model's language pretraining (trainer.reading).
READING = "reading"


@dataclass
class Sample:
    prior: str                   # RAW | TRAJ_AUG | ENV_ANCHORED | EXTERNAL (| READING)
    system: str                  # system prompt ("" for none)
    user: str                    # user prompt text
    image: np.ndarray | None     # H x W x 3 uint8 rgb; None for text-only data (e.g. OpenO1-SFT)
    response: str                # the target; the SFT loss is on these tokens only
    subtype: str = ""            # e.g. "masked_action", "absolute_grounding"
    level: str = ""              # "high" | "low"
    episode_id: str = ""
    step: int = -1
