"""`era collect --resets-only`: fresh scenes through the graph, recorded, and turned into grounding priors."""
import numpy as np

from trainer.collect import collect
from trainer.datasets import build_prior, load_episodes
from trainer.sample import ENV_ANCHORED


def test_reset_scenes_are_recorded_and_become_grounding_samples(tmp_path):
    result = collect("low", ["base", "spatial"], 2, "train", tmp_path / "scenes", 64, namespace="/collect_scenes",
                     progress=lambda _: None, resets_only=True)
    assert result["scenes"] == 4
    episodes = load_episodes([tmp_path / "scenes"])
    assert sorted((ep.task.subset, ep.task.index) for ep in episodes) == [("base", 0), ("base", 1), ("spatial", 0),
                                                                         ("spatial", 1)]
    for ep in episodes:
        assert list(ep.observations) == [0] and list(ep.states) == [0] and not ep.actions
        assert ep.states[0].objects_left_to_right
    samples = build_prior(ENV_ANCHORED, episodes)
    assert {s.episode_id for s in samples} == {ep.episode_id for ep in episodes}
    frames = {ep.episode_id: ep.observations[0].image for ep in episodes}
    assert all(np.array_equal(s.image, frames[s.episode_id]) and s.step == 0 for s in samples)
