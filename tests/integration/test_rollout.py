"""PPO rollouts through the real graph: two namespaces, each with a sim node and a reward node in their
own processes, the trainer acting in both with one batched generate call per turn."""
import os

os.environ["HF_HUB_OFFLINE"] = "1"

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402

from agent_node.policy import SamplingOptions  # noqa: E402
from trainer.rollout import EpisodeSpec, collect, environments  # noqa: E402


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


def test_a_sim_node_killed_mid_rollout_costs_one_retry_and_no_half_episode(policy, tmp_path):
    import re
    import signal
    import threading
    import time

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
