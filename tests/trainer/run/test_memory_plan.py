"""`era plan`'s figures against a real EPL step on this CPU: the parameter counts exactly, the activations
(the bytes autograd saves in the forward) within 20 %, on two VLM families."""
import random

import numpy as np
import pytest
import torch

from agent_node.tiny_model import init_tiny_model, sample_dialogue
from trainer.epl.config import EPLConfig
from trainer.epl.sample import TRAJ_AUG, Sample
from trainer.epl.sft import collate, encode_sample, setup_model, stage_optimizer, train_step
from trainer.run.memory_plan import PlanConfig, count_parameters, model_bytes, plan
from trainer.run.processes import init_processes


def saved_bytes_of_one_step(model_dir, level: str, image_size: int) -> tuple[dict, int, int, int]:
    """One EPL step of one sample under bf16 autocast: (bytes by part, sequence length, scored tokens,
    trainable parameters), the activations counted as the distinct storages autograd saved."""
    cfg = EPLConfig(model=str(model_dir), out="", shared_prefix=False, bf16="on", lr=1e-4)
    procs = init_processes("cpu")
    system, user, response = sample_dialogue(random.Random(0), level)
    image = np.random.default_rng(0).integers(0, 256, (image_size, image_size, 3), dtype=np.uint8)
    sample = Sample(TRAJ_AUG, system, user, image, response, level=level, episode_id="e", step=0)
    policy, forward, params = setup_model(cfg, None, procs, [[sample]])
    optimizer, scheduler = stage_optimizer(cfg, params, 4)
    batch = collate([encode_sample(policy, sample, cfg.max_seq_length)], policy.tokenizer.pad_token_id)
    labelled = (batch["labels"] != -100).nonzero()[:, 1]
    scored = batch["labels"].shape[1] - int(labelled[0]) + 1
    storages = {}

    def pack(t):
        storages[t.untyped_storage().data_ptr()] = t.untyped_storage().nbytes()
        return t

    with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t):
        train_step(forward, [batch], params, optimizer, scheduler, cfg, procs, True, (0, 0))
    state = sum(s.numel() * s.element_size() for st in optimizer.state.values() for s in st.values() if s.ndim)
    weights = sum(p.numel() * p.element_size() for p in policy.model.parameters())
    trainable = sum(p.numel() for p in params)
    return ({"weights": weights, "optimizer": state, "activations": sum(storages.values())},
            batch["input_ids"].shape[1], scored, trainable)


@pytest.mark.parametrize("family,size,level", [("qwen2_5_vl", "xs", "high"), ("idefics3", "s", "low")])
def test_the_plan_matches_a_real_epl_step(tmp_path, family, size, level):
    model = init_tiny_model(tmp_path / "m", size=size, image_size=112, family=family)
    measured, tokens, scored, trainable = saved_bytes_of_one_step(model, level, 112)
    counts = count_parameters(str(model))
    planned = model_bytes(counts, PlanConfig(model=str(model), micro_batch_size=1, seq_length=tokens,
                                             response_tokens=scored), "ddp")
    assert planned["weights"] == measured["weights"]
    assert planned["gradients"] == 4 * trainable and planned["optimizer"] == measured["optimizer"] == 8 * trainable
    ratio = planned["activations"] / measured["activations"]
    assert 0.8 <= ratio <= 1.2, (tokens, scored, planned["activations"], measured["activations"])


def test_a_3b_shape_plans_at_full_depth_and_lora_and_sharding_fit_where_ddp_does_not():
    full = plan(PlanConfig(shape="qwen2.5-vl-3b", gpus=2))
    counts = full["counts"]
    assert counts["layers"] == 36 and 3.7e9 < counts["total"] < 3.8e9   # Qwen2.5-VL-3B: 3.75 B parameters
    ddp, fsdp = full["ppo"]["ddp"], full["ppo"]["fsdp"]
    assert not ddp["fits"] and fsdp["total"] < ddp["total"]
    assert fsdp["parts"]["actor optimizer"] == pytest.approx(ddp["parts"]["actor optimizer"] / 2)
    lora = plan(PlanConfig(shape="qwen2.5-vl-3b", gpus=1, lora_rank=16))
    assert lora["ppo"]["ddp"]["fits"] and 1e7 < lora["counts"]["trainable_lora"] < 1e8


def test_a_folder_or_a_shape_must_be_named():
    with pytest.raises(ValueError, match="one of them"):
        plan(PlanConfig())
