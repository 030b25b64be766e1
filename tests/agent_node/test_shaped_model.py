"""The 3B-shaped model (Qwen2.5-VL-3B's widths, heads, vocabulary and ViT; 2 layers; bf16) on the path a
user with the real one takes: built and planned, one low-level episode through the ROS graph sampled in bf16
without leaving the tokenizer, one PPO update of a bf16 actor and critic on it, and one EPL step. Slow: a
1.1 GB folder, about 9 GB for the EPL step (float32 weights and AdamW state on a CPU)."""
import dataclasses
import json
import random

import numpy as np
import pytest

from agent_node.shaped_model import SHAPES, init_shaped_model

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return init_shaped_model(tmp_path_factory.mktemp("shaped") / "q3b", layers=2, image_size=56)


@pytest.fixture(scope="module")
def episode(folder, tmp_path_factory):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.policy import SamplingOptions
    from trainer.rl.rollout import EpisodeSpec, collect, environments

    actor = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu", dtype="bfloat16"))
    nodes = [{"name": "sim_node", "executable": "era-sim-node", "parameters": {"suite": "low", "image_size": 56}},
             {"name": "reward_node", "executable": "era-reward-node"}]
    with environments(nodes, ["/shaped0"], workdir=tmp_path_factory.mktemp("graph")) as envs:
        [played] = collect(actor, envs, [EpisodeSpec("base", 0)],
                           SamplingOptions(max_new_tokens=6, temperature=1.0, seed=0), turn_timeout=120)
    return actor, played


def test_the_folder_has_the_3b_shape_and_plans_as_its_parameters(folder):
    from trainer.run.memory_plan import count_parameters

    shape, config = SHAPES["qwen2.5-vl-3b"], json.loads((folder / "config.json").read_text())
    text, vision = config["text_config"], config["vision_config"]
    assert (text["hidden_size"], text["num_attention_heads"], text["num_key_value_heads"], text["vocab_size"],
            text["intermediate_size"], text["num_hidden_layers"]) == (2048, 16, 2, 151936, 11008, 2)
    assert (vision["hidden_size"], vision["depth"], config["dtype"]) == (shape.size.vision_hidden_size, 2, "bfloat16")
    assert count_parameters(str(folder)).total == 542_939_248


def test_an_episode_through_the_graph_samples_only_tokens_the_tokenizer_has(episode):
    actor, played = episode
    assert played.turns and all(len(t.token_ids) == len(t.logprobs) for t in played.turns)
    assert all(0 <= i < len(actor.tokenizer) for t in played.turns for i in t.token_ids)


def test_one_ppo_update_of_a_bf16_actor_and_critic(folder, episode):
    from tests.trainer.rl.test_ppo import update_and_watch
    from trainer.rl.config import PPOConfig
    from trainer.rl.critic import Critic

    actor, played = episode
    played = dataclasses.replace(played, turns=played.turns[:2])   # two turns are enough for one mini-batch
    critic = Critic(folder, dtype="bfloat16")
    losses, actor_moved, critic_moved = update_and_watch(1, [played], actor, critic,
                                                         PPOConfig(minibatch_turns=2, temperature=1.0))
    assert actor_moved and critic_moved and all(np.isfinite(m["value_loss"]) for m in losses[1:])


def test_one_epl_step(folder, tmp_path):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.tiny_model import sample_dialogue
    from trainer.epl.config import EPLConfig
    from trainer.epl.sample import RAW, Sample
    from trainer.epl.sft import train

    system, user, response = sample_dialogue(random.Random(0), "low")
    image = np.random.default_rng(0).integers(0, 256, (56, 56, 3), dtype=np.uint8)
    samples = [Sample(RAW, system, user, image, response, level="low", episode_id="e", step=0)]
    result = train(EPLConfig(model=str(folder), out=str(tmp_path), curriculum="raw", batch_size=1, micro_batch_size=1,
                             max_steps=1, save_interval=0, lr=1e-4, progress=False), {RAW: samples})
    assert result.steps == 1 and np.isfinite(result.final_loss)
    assert HFPolicy(HFPolicyConfig(model=str(tmp_path), device="cpu")).model.config.text_config.hidden_size == 2048
