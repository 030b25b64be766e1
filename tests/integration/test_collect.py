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


def test_a_perturbed_experts_mistakes_are_history_and_its_repairs_are_targets(tmp_path):
    from era_ros.agent_framework.response import parse_response
    from sim_node.expert_node import REPLAN
    from trainer.sample import RAW

    result = collect("high", ["base"], 3, "train", tmp_path / "demos", 32, namespace="/collect_mistakes",
                     progress=lambda _: None, mistake_rate=0.5)
    assert result["subsets"]["base"]["success"] == 3
    episodes = load_episodes([tmp_path / "demos"])
    refused = [(ep, t) for ep in episodes for t in ep.turns() if not t.carried_out]
    assert refused
    targets = {(s.episode_id, s.step): s for s in build_prior(RAW, episodes)}
    for ep, turn in refused:
        assert (ep.episode_id, turn.observation.step) not in targets
        repair = targets[ep.episode_id, turn.observation.step + 1]
        thought = parse_response(repair.response, "high", ep.task.skills).thought
        reason = ep.observations[turn.observation.step + 1].feedback.removeprefix("Last action is invalid.").strip()
        assert thought.startswith(REPLAN) and f"was invalid: {reason}" in thought
