"""One backend for every VLM family: a tiny random folder of each (Qwen2.5-VL, Idefics3 / SmolVLM, LLaVA) opens
with the plain Auto classes, generates through HFPolicy, re-scores its own sample to the rollout's log-probs,
takes one EPL step (a batch mixing image and text-only samples, through the shared-prefix forward) and one
PPO update with a critic of its own family. The pretrained default (an Idefics3 folder) is checked in a slow
test."""
from __future__ import annotations

import random

import numpy as np
import pytest
import torch

from agent_node.families import FAMILIES
from agent_node.policy import Prompt, SamplingOptions
from agent_node.tiny_model import init_tiny_model, sample_dialogue

IMAGE_SIZE = 112


@pytest.fixture(scope="module", params=sorted(FAMILIES))
def folder(request, tmp_path_factory):
    return init_tiny_model(tmp_path_factory.mktemp(request.param) / "xs", size="xs", image_size=IMAGE_SIZE,
                           family=request.param)


def prompt(seed: int, level: str = "low", image: bool = True) -> tuple[Prompt, str]:
    system, user, response = sample_dialogue(random.Random(seed), level)
    pixels = np.random.default_rng(seed).integers(0, 256, (IMAGE_SIZE, IMAGE_SIZE, 3), dtype=np.uint8)
    return Prompt(system, user, pixels if image else None), response


def sampled_episode(actor):
    """Two sampled turns of the actor, rewarded 0 then 1: an episode one PPO update can learn from."""
    from trainer.rl.rollout import EpisodeRecord, TurnRecord

    turns = []
    for k, reward in enumerate((0.0, 1.0)):
        p, _ = prompt(k)
        g = actor.generate(p, SamplingOptions(max_new_tokens=6, temperature=1.0, seed=k))
        turns.append(TurnRecord(p, g.token_ids, g.logprobs, g.text, True, reward=reward))
    return EpisodeRecord("/ppo0", "e0", "base", 0, "train", 0, success=True, turns=turns)


def test_the_folder_opens_with_the_auto_classes_as_its_family(folder):
    from transformers import AutoModelForImageTextToText, AutoProcessor

    from agent_node.families import family_of

    model, processor = AutoModelForImageTextToText.from_pretrained(folder), AutoProcessor.from_pretrained(folder)
    assert model.config.model_type == family_of(folder).name
    assert hasattr(processor, "image_processor") and processor.chat_template


def test_generation_is_rescored_to_the_rollouts_log_probs(folder):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig

    policy = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    p, _ = prompt(0)
    g = policy.generate(p, SamplingOptions(max_new_tokens=12, temperature=1.0, seed=0))
    assert g.token_ids and not set(g.token_ids) & set(policy.suppressed)   # no image placeholder sampled
    with torch.no_grad():
        again = policy.response_logprobs(p, g.token_ids)
    assert (again - torch.tensor(g.logprobs)).abs().max().item() <= 1e-4
    batch = policy.generate_batch([p, prompt(1)[0]], SamplingOptions(max_new_tokens=4))
    assert len(batch) == 2 and all(b.token_ids for b in batch)


def test_one_epl_step_over_image_and_text_only_samples(folder, tmp_path):
    from trainer.epl.config import EPLConfig
    from trainer.epl.sample import RAW, Sample
    from trainer.epl.sft import train

    samples = []
    for i in range(4):
        p, response = prompt(i, image=i != 1)
        samples.append(Sample(RAW, p.system, p.user, p.image, response, level="low", episode_id="e", step=i))
    result = train(EPLConfig(model=str(folder), out=str(tmp_path), curriculum="raw", batch_size=4, micro_batch_size=4,
                             max_steps=3, save_interval=0, lr=1e-3, progress=False), {RAW: samples})
    assert result.steps == 3 and np.isfinite(result.final_loss) and result.final_loss < result.first_loss


def test_one_ppo_update_with_a_critic_of_the_family(folder):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from tests.trainer.rl.test_ppo import update_and_watch
    from trainer.rl.config import PPOConfig
    from trainer.rl.critic import Critic

    actor, critic = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), Critic(folder)
    losses, actor_moved, critic_moved = update_and_watch(1, [sampled_episode(actor)], actor, critic,
                                                         PPOConfig(minibatch_turns=2, temperature=1.0, gae="bi"))
    assert actor_moved and critic_moved and all(np.isfinite(m["value_loss"]) for m in losses[1:])


@pytest.mark.slow
def test_the_pretrained_default_is_smollm2_inside_a_smolvlm_folder(tmp_path):
    """Built from the installed GGUF: opens with the Auto classes, answers a text question as SmolLM2-Instruct
    does, costs 49 image tokens a camera frame, and keeps the ERA tags as text through a save."""
    from transformers import AutoModelForImageTextToText

    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.pretrained_model import init_pretrained_model

    folder = init_pretrained_model(tmp_path / "smol")
    assert type(AutoModelForImageTextToText.from_pretrained(folder)).__name__ == "Idefics3ForConditionalGeneration"
    policy = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    answer = policy.generate(Prompt("You are a helpful assistant.", "What is the capital of France?", None),
                             SamplingOptions(max_new_tokens=16))
    assert "Paris" in answer.text
    image = policy.build_inputs(prompt(0)[0])
    assert int((image["input_ids"] == policy.model.config.image_token_id).sum()) == 49
    # The ERA tags are text the pretrained tokenizer spells, in the folder and in every checkpoint saved from it.
    policy.save_pretrained(tmp_path / "saved")
    for loaded in (policy, HFPolicy(HFPolicyConfig(model=str(tmp_path / "saved"), device="cpu"))):
        assert loaded.model.config.era_tags == "text" and "<|think_start|>" not in loaded.tokenizer.get_vocab()
        assert len(loaded.tokenizer("<|think_start|>", add_special_tokens=False)["input_ids"]) > 1
        assert loaded.model.get_input_embeddings().num_embeddings == len(loaded.tokenizer)
