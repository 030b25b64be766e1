"""LoRA through peft on the real xs model: adapters only on the language model, a plain folder that answers
as the adapted model does, EPL with LoRA resumed bit for bit, and a PPO update of LoRA actor and critic whose
value head trains in full."""
import random

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from agent_node.hf_backend import HFPolicy, HFPolicyConfig
from agent_node.policy import Prompt
from agent_node.tiny_model import init_tiny_model, sample_dialogue
from era_ros.errors import InputError
from trainer.run.lora import ADAPTER_FILE, add_adapters, load_trainable, save_policy


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return init_tiny_model(tmp_path_factory.mktemp("lora") / "xs", size="xs", image_size=56, seed=0)


def test_adapters_sit_on_the_language_model_and_the_projector_keeps_training(folder):
    policy = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    policy.freeze_vision(train_merger=True)
    trainable = add_adapters(policy, 4)
    names = {n for n, p in policy.model.named_parameters() if p.requires_grad}
    adapters = {n for n in names if ".lora_" in n}
    assert adapters and all("visual" not in n and "language_model" in n for n in adapters)
    assert names - adapters == {n for n, _ in policy.family.projector(policy.model).named_parameters(prefix="model.visual.merger")}
    assert trainable == sum(p.numel() for p in policy.model.parameters() if p.requires_grad)
    with pytest.raises(InputError, match="at least 1"):
        add_adapters(HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), 0)


def test_the_saved_folder_is_plain_and_answers_as_the_adapted_model(folder, tmp_path):
    policy = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    add_adapters(policy, 4)
    torch.manual_seed(0)
    for name, p in policy.model.named_parameters():
        if ".lora_B." in name:   # B starts at zero: give the adapters an effect to merge
            torch.nn.init.normal_(p, std=0.05)
    system, user, _ = sample_dialogue(random.Random(0), "low")
    prompt = Prompt(system, user, np.zeros((56, 56, 3), np.uint8))
    with torch.no_grad():
        adapted = policy.model(**policy.build_inputs(prompt)).logits
        base = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
        assert (base.model(**base.build_inputs(prompt)).logits - adapted).abs().max() > 1e-2
    save_policy(policy, tmp_path / "out")
    assert not any(".lora_" in k or "base_layer" in k for k in load_file(str(tmp_path / "out" / "model.safetensors")))
    plain = HFPolicy(HFPolicyConfig(model=str(tmp_path / "out"), device="cpu"))
    with torch.no_grad():
        merged = plain.model(**plain.build_inputs(prompt)).logits
    assert (merged - adapted).abs().max().item() < 1e-4
    fresh = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    add_adapters(fresh, 4)
    load_trainable(fresh, tmp_path / "out")
    with torch.no_grad():
        assert torch.equal(fresh.model(**fresh.build_inputs(prompt)).logits, adapted)
    with pytest.raises(InputError, match="not written by a LoRA run"):
        load_trainable(fresh, folder)


def test_epl_with_lora_resumes_bit_for_bit(folder, tmp_path):
    from tests.trainer.epl.test_sft import config, make_samples
    from trainer.epl.sample import TRAJ_AUG
    from trainer.epl.sft import train

    data = {TRAJ_AUG: make_samples(TRAJ_AUG, 8, seed=2)}
    common = dict(curriculum="traj_aug", batch_size=2, micro_batch_size=2, max_steps=4, save_interval=2, lr=3e-3,
                  lora_rank=4)
    full = train(config(folder, tmp_path / "full", **common), data)
    resumed = train(config(folder, tmp_path / "resumed", resume=str(tmp_path / "full" / "checkpoint-2"), **common),
                    data)
    assert full.steps == resumed.steps == 4 and full.final_loss == resumed.final_loss
    a, b = (load_file(str(tmp_path / run / ADAPTER_FILE)) for run in ("full", "resumed"))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    weights = load_file(str(tmp_path / "full" / "model.safetensors"))
    before = load_file(str(folder / "model.safetensors"))
    moved = [k for k in before if not torch.equal(before[k], weights[k])]
    assert moved and all("proj" in k or "merger" in k for k in moved)   # the adapted projections, merged in


def test_a_ppo_update_moves_the_adapters_and_the_whole_value_head(folder):
    from tests.agent_node.test_families import sampled_episode
    from tests.trainer.rl.test_ppo import update_and_watch
    from trainer.rl.config import PPOConfig
    from trainer.rl.critic import Critic

    actor, critic = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu")), Critic(folder)
    add_adapters(actor, 4)
    add_adapters(critic.backbone, 4)
    frozen = {n: p.detach().clone() for n, p in actor.model.named_parameters() if not p.requires_grad}
    episode = sampled_episode(actor)
    head = critic.head.weight.detach().clone()
    _, actor_moved, critic_moved = update_and_watch(1, [episode], actor, critic, PPOConfig(minibatch_turns=2))
    assert actor_moved and critic_moved and not torch.equal(head, critic.head.weight)
    assert all(torch.equal(p, frozen[n]) for n, p in actor.model.named_parameters() if n in frozen)


def test_a_resumed_lora_ppo_run_gets_its_adapters_and_head_back(folder, tmp_path):
    from trainer.rl.config import PPOConfig
    from trainer.rl.ppo import load_models
    from trainer.run.processes import Processes

    procs = Processes(0, 1, "cpu", False)
    actor, critic = load_models(PPOConfig(model=str(folder), lora_rank=4), procs, tmp_path)
    torch.manual_seed(1)
    with torch.no_grad():
        for p in [p for p in actor.model.parameters() if p.requires_grad] + list(critic.parameters()):
            if p.requires_grad:
                p.add_(torch.randn_like(p) * 0.01)
    save_policy(actor, tmp_path / "actor")
    critic.save_pretrained(tmp_path / "critic")
    again_actor, again_critic = load_models(PPOConfig(model=str(folder), lora_rank=4, resume=True), procs, tmp_path)
    for old, new in ((actor.model, again_actor.model), (critic, again_critic)):
        assert all(torch.equal(a, b) for a, b in zip(old.state_dict().values(), new.state_dict().values()))
