"""The shared-prefix forward is the plain forward computed with less work: same logits, same gradients."""
import random

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from agent_node.tiny_model import sample_dialogue
from trainer.epl.sft import IGNORE_INDEX, collate, encode_sample
from trainer.epl.sample import RAW, Sample
from trainer.epl.shared_prefix import SharedPrefixLM, common_prefix_length

IMAGE_SIZE = 112


@pytest.fixture(scope="module")
def policy(tmp_path_factory):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig
    from agent_node.tiny_model import init_tiny_model

    folder = init_tiny_model(tmp_path_factory.mktemp("prefix") / "xs", size="xs", image_size=IMAGE_SIZE, seed=0)
    policy = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    policy.model.train()
    return policy


def batch(policy, level: str, text_only: tuple[int, ...] = (), n: int = 3, seed: int = 0):
    rng, pixels = random.Random(seed), np.random.default_rng(seed)
    samples = []
    for i in range(n):
        system, user, response = sample_dialogue(rng, level)
        image = None if i in text_only else pixels.integers(0, 256, (IMAGE_SIZE, IMAGE_SIZE, 3), dtype=np.uint8)
        samples.append(Sample(RAW, system, user, image, response, level=level, episode_id="e", step=i))
    out = collate([encode_sample(policy, s, 8192) for s in samples], policy.tokenizer.pad_token_id)
    return out, out.pop("labels")


def loss_and_grads(model, logits, labels, offset):
    model.zero_grad(set_to_none=True)
    nll = F.cross_entropy(logits[:, :-1].flatten(0, 1), labels[:, offset + 1:].flatten(), ignore_index=IGNORE_INDEX,
                          reduction="sum")
    nll.backward()
    grads = {n: p.grad.clone() for n, p in model.named_parameters() if p.grad is not None}
    model.zero_grad(set_to_none=True)
    return nll.item(), grads


@pytest.mark.parametrize("level,text_only", [("low", ()), ("high", ()), ("low", (1,))])
def test_logits_and_gradients_equal_the_plain_forward(policy, level, text_only):
    inputs, labels = batch(policy, level, text_only)
    model = policy.model
    plain, offset0 = SharedPrefixLM(model, policy.family, policy.suppressed, enabled=False)(**inputs)
    shared, offset = SharedPrefixLM(model, policy.family, policy.suppressed)(**inputs)
    assert offset0 == 0
    # The system turn is shared; the prefix stops before any image token and where the rows first differ.
    assert offset > 300
    vision = (inputs["mm_token_type_ids"] != 0) | torch.isin(inputs["input_ids"], torch.tensor(policy.suppressed))
    assert offset == common_prefix_length(inputs["input_ids"], inputs["attention_mask"], vision)
    assert torch.allclose(shared, plain[:, offset:], atol=1e-5)
    loss_plain, grads_plain = loss_and_grads(model, plain, labels, 0)
    loss_shared, grads_shared = loss_and_grads(model, shared, labels, offset)
    assert loss_shared == pytest.approx(loss_plain, rel=1e-5)
    assert grads_plain.keys() == grads_shared.keys()
    for name, g in grads_plain.items():
        assert torch.allclose(grads_shared[name], g, atol=1e-4, rtol=1e-3), name


def test_prefix_stops_at_the_first_image_token_and_the_first_difference():
    ids = torch.tensor([[1, 2, 3, 9, 9, 5], [1, 2, 3, 9, 9, 6]])
    mask = torch.ones_like(ids)
    no_image = torch.zeros_like(ids, dtype=torch.bool)
    assert common_prefix_length(ids, mask, no_image) == 5
    assert common_prefix_length(ids, mask, ids == 9) == 3   # 9: an image placeholder
    mask[1, 2] = 0
    assert common_prefix_length(ids, mask, no_image) == 2


def test_a_single_row_or_a_short_prefix_runs_the_plain_forward(policy):
    inputs, _ = batch(policy, "low", n=1)
    _, offset = SharedPrefixLM(policy.model, policy.family, policy.suppressed)(**inputs)
    assert offset == 0
