"""The curricula are the paper's six EPL configurations, with epochs that can be overridden per stage."""
import pytest

from trainer.epl.curriculum import CURRICULA, Stage, resolve_curriculum
from trainer.epl.sample import ENV_ANCHORED, EXTERNAL, RAW, TRAJ_AUG


def test_curricula_are_the_papers_six_configurations():
    assert CURRICULA == {
        "raw": (Stage((RAW,), 2),),
        "traj_aug": (Stage((TRAJ_AUG,), 2),),
        "env_anc+raw": (Stage((ENV_ANCHORED,), 1), Stage((RAW,), 2)),
        "ext_know+raw": (Stage((EXTERNAL,), 1), Stage((RAW,), 2)),
        "env_anc+traj_aug": (Stage((ENV_ANCHORED,), 1), Stage((TRAJ_AUG,), 2)),
        "ext_know+traj_aug": (Stage((EXTERNAL,), 1), Stage((TRAJ_AUG,), 2)),
    }
    assert resolve_curriculum("env_anc+raw", (3, 5)) == (Stage((ENV_ANCHORED,), 3), Stage((RAW,), 5))
    with pytest.raises(ValueError, match="2 stage"):
        resolve_curriculum("env_anc+raw", (1,))
    with pytest.raises(ValueError, match="unknown curriculum"):
        resolve_curriculum("mixed", ())
