"""The pipeline's EPL budget: `train_steps` are the trajectories' steps in every curriculum, and a prior
stage before them adds its own epochs instead of taking a share of them."""
from trainer.epl.curriculum import resolve_curriculum
from trainer.epl.sample import ENV_ANCHORED, RAW, TRAJ_AUG
from trainer.epl.sft import plan_steps
from trainer.pipeline.stages import stage_epochs


def test_the_trajectory_stage_gets_the_steps_whatever_comes_before_it():
    samples = {RAW: [None] * 56, TRAJ_AUG: [None] * 56, ENV_ANCHORED: [None] * 1959}
    cases = {"raw": [], "traj_aug": [], "env_anc+raw": [123], "env_anc+traj_aug": [123]}   # 1,959 / 16 -> 123
    for curriculum, prior_steps in cases.items():
        stages = resolve_curriculum(curriculum)
        epochs = stage_epochs(stages, samples, 16, 400)
        epoch_steps = [-(-sum(len(samples[p]) for p in s.priors) // 16) for s in stages]
        assert plan_steps(resolve_curriculum(curriculum, epochs), epoch_steps, 0) == prior_steps + [400], curriculum
    # a budget that is not a whole number of epochs is rounded to one, never to none
    assert stage_epochs(resolve_curriculum("raw"), samples, 16, 10) == (2,)
    assert stage_epochs(resolve_curriculum("raw"), samples, 16, 1) == (1,)
