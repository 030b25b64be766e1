"""PPO rollouts through the real graph: two namespaces, each with a sim node and a reward node in their
own processes, the trainer acting in both with one batched generate call per turn."""
import os
import time

import numpy as np
import pytest
import torch

from agent_node.policy import SamplingOptions
from trainer.rl.rollout import EpisodeSpec, collect, environments


@pytest.fixture(scope="module")
def policy(tmp_path_factory):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.tiny_model import init_tiny_model

    folder = init_tiny_model(tmp_path_factory.mktemp("rollout") / "xs", size="xs", image_size=56, seed=0)
    return HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))


def test_two_namespaces_play_batched_turns_with_their_rewards(policy, tmp_path):
    nodes = [{"name": "sim_node", "executable": "era-sim-node", "parameters": {"suite": "low", "image_size": 56}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    specs = [EpisodeSpec("base", i) for i in range(3)]
    sampling = SamplingOptions(max_new_tokens=8, temperature=1.0, seed=0)
    with environments(nodes, ["/ro0", "/ro1"], workdir=tmp_path) as envs:
        episodes = collect(policy, envs, specs, sampling, turn_timeout=60)
    assert sorted((e.subset, e.index) for e in episodes) == [("base", 0), ("base", 1), ("base", 2)]
    assert {e.namespace for e in episodes} == {"/ro0", "/ro1"}
    for ep in episodes:
        # 8 tokens cannot hold an action: every turn is refused, the episode runs to its step limit
        assert not ep.success and ep.truncated and ep.final_prompt is not None
        assert all(not t.parse_ok and t.reward_terms[0] == 0 for t in ep.turns)
        assert all(len(t.token_ids) == len(t.logprobs) == 8 for t in ep.turns)
        assert [t.prompt.user.splitlines()[0] for t in ep.turns] == [ep.turns[0].prompt.user.splitlines()[0]] * len(ep.turns)
    turn = episodes[0].turns[1]
    with torch.no_grad():
        rescored = policy.response_logprobs(turn.prompt, turn.token_ids, sampling.temperature)
    np.testing.assert_allclose(rescored.numpy(), turn.logprobs, atol=1e-4)


@pytest.mark.slow   # ~50 s; the default run's sim-node kill is tests/faults/test_node_faults.py
def test_a_sim_node_killed_mid_rollout_costs_one_retry_and_no_half_episode(policy, tmp_path):
    import re
    import signal
    import threading

    nodes = [{"name": "sim_node", "executable": "era-sim-node", "parameters": {"suite": "low", "image_size": 56}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    specs = [EpisodeSpec("base", i) for i in range(3)]
    killed = []

    def kill_when_playing(envs):
        victim = envs[1]
        while victim.episode is None or len(victim.episode.turns) < 3:
            time.sleep(0.01)
        log = (tmp_path / "graph_ro_k1.log").read_text()
        pid = int(re.search(r"started sim_node \(pid (\d+)\)", log).group(1))
        os.kill(pid, signal.SIGKILL)
        killed.append((victim.episode.subset, victim.episode.index))

    with environments(nodes, ["/ro_k0", "/ro_k1"], workdir=tmp_path) as envs:
        threading.Thread(target=kill_when_playing, args=(envs,), daemon=True).start()
        episodes = collect(policy, envs, specs, SamplingOptions(max_new_tokens=4, temperature=1.0, seed=0),
                           turn_timeout=15)
        retries = [env.retries for env in envs]
    assert len(killed) == 1 and retries == [0, 1]
    assert sorted((e.subset, e.index) for e in episodes) == [("base", 0), ("base", 1), ("base", 2)]
    steps = {e.index: len(e.turns) for e in episodes}
    assert len(set(steps.values())) == 1            # every episode, the replayed one too, ran to its step limit
    assert all(t.reward_terms != (0.0, 0.0, 0.0) or t.reward == 0.0 for e in episodes for t in e.turns)


class RecordedResponses:
    """A policy that answers with the responses of a recorded expert episode, turn by turn, so a rollout
    through the real graph succeeds without a trained model (token ids from the model's tokenizer)."""

    def __init__(self, tokenizer, texts):
        self.tokenizer, self.texts = tokenizer, list(texts)

    def generate_batch(self, prompts, options):
        from agent_node.policy import Generation

        assert len(prompts) == 1
        text = self.texts.pop(0)
        ids = self.tokenizer(text, add_special_tokens=False)["input_ids"]
        return [Generation(text=text, token_ids=ids, logprobs=[0.0] * len(ids), prompt_tokens=0)]


def test_a_rollout_bag_is_epl_data_like_a_collected_one(policy, tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    from era_ros.bags.recording import recording, wait_for_recorder
    from trainer.epl.datasets import build_prior, load_episodes
    from trainer.epl.sample import RAW

    root = Path(__file__).resolve().parents[2]
    collected = [e for e in load_episodes([root / "bags" / "sample_low"]) if e.episode_id.startswith("low-base-train-0-")]
    assert len(collected) == 1 and collected[0].success
    responses = [t.action.raw_text for t in collected[0].turns()]
    nodes = [{"name": "sim_node", "executable": "era-sim-node", "parameters": {"suite": "low", "image_size": 56}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    bag = tmp_path / "rollouts" / "rb0"
    with environments(nodes, ["/rb0"], workdir=tmp_path) as envs:
        with recording(bag, "/rb0"):
            wait_for_recorder(envs[0].client)
            [episode] = collect(RecordedResponses(policy.tokenizer, responses), envs, [EpisodeSpec("base", 0)],
                                SamplingOptions(), turn_timeout=60)
            time.sleep(1.0)   # the last reward reaches the recorder too
    assert episode.success and len(episode.turns) == len(responses)

    rolled = load_episodes([bag])
    assert len(rolled) == 1 and rolled[0].success and rolled[0].complete
    ours, theirs = build_prior(RAW, rolled), build_prior(RAW, collected)
    assert [(s.user, s.response) for s in ours] == [(s.user, s.response) for s in theirs]

    era = [sys.executable, "-m", "era_ros.cli"]
    stats = subprocess.run([*era, "dataset", "stats", str(bag), "--json"], capture_output=True, text=True, timeout=120)
    assert stats.returncode == 0, stats.stderr
    raw = [r for r in json.loads(stats.stdout.strip().splitlines()[-1])["rows"] if r["prior"] == RAW]
    assert raw == [dict(raw[0], traj=1, samples=len(responses))]
    trained = subprocess.run([*era, "train", "epl", "--bags", str(bag.parent), "--model", policy.cfg.model,
                              "--out", str(tmp_path / "epl"), "--curriculum", "raw", "--max-steps", "2",
                              "--batch-size", "1", "--micro-batch-size", "1", "--no-progress", "--json"],
                             capture_output=True, text=True, timeout=300)
    assert trained.returncode == 0, trained.stdout[-2000:] + trained.stderr[-2000:]
    result = json.loads(trained.stdout.strip().splitlines()[-1])
    assert result["steps"] == 2 and result["samples"] == 2 and result["final_loss"] > 0
