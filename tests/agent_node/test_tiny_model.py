"""The embedded default: init -> save -> load offline -> generate, and the properties PPO and the parser
rely on (single-token integers, special tokens kept, log-probs that re-scoring reproduces)."""
import os

import numpy as np
import pytest
import torch

from agent_node.hf_backend import HFPolicy, HFPolicyConfig, load_processor
from agent_node.policy import Prompt, SamplingOptions
from agent_node.tiny_model import MAX_INTEGER_TOKEN, init_tiny_model
from era_ros.agent_framework.response import SPECIAL_TOKENS, format_response, format_skill_action, format_vector_action, parse_response


def test_folder_is_a_safetensors_checkpoint_loadable_offline(tiny_model_dir):
    assert os.environ["HF_HUB_OFFLINE"] == "1"
    files = set(os.listdir(tiny_model_dir))
    assert {"config.json", "model.safetensors", "tokenizer.json", "processor_config.json",
            "chat_template.jinja", "generation_config.json"} <= files
    assert not any(f.endswith(".bin") for f in files)
    processor = load_processor(tiny_model_dir)
    assert type(processor.image_processor).__name__ == "Qwen2VLImageProcessorPil"
    assert processor.tokenizer.convert_tokens_to_ids("<|image_pad|>") == processor.image_token_id


def test_generate_from_loaded_folder(tiny_policy, prompt):
    gen = tiny_policy.generate(prompt, SamplingOptions(max_new_tokens=12))
    inputs = tiny_policy.build_inputs(prompt)
    assert gen.prompt_tokens == inputs["input_ids"].shape[1]
    assert int((inputs["input_ids"] == tiny_policy.model.config.image_token_id).sum()) == 16  # 112 px image
    assert 0 < len(gen.token_ids) <= 12 and len(gen.logprobs) == len(gen.token_ids)
    assert all(lp <= 0 for lp in gen.logprobs)
    assert gen.text == tiny_policy.decode(gen.token_ids)
    assert gen.seconds > 0
    # Greedy decoding is deterministic; the untrained output is still parsed (and rejected) without error.
    assert tiny_policy.generate(prompt, SamplingOptions(max_new_tokens=12)).token_ids == gen.token_ids
    assert not parse_response(gen.text, "low").ok


def test_integers_of_the_action_space_are_single_tokens(tiny_policy):
    tok = tiny_policy.tokenizer
    for n in range(MAX_INTEGER_TOKEN + 1):
        assert len(tok.encode(str(n))) == 1, n
    pieces = tok.convert_ids_to_tokens(tok.encode(format_vector_action([35, 15, 120, 0, 60, 100, 1])))
    assert [p for p in pieces if p.isdigit()] == ["35", "15", "120", "0", "60", "100", "1"]


@pytest.mark.parametrize("action", [format_vector_action([35, 15, 27, 0, 60, 90, 1]),
                                    format_skill_action(12, "find a Apple")])
def test_era_special_tokens_are_atomic_and_survive_decode(tiny_policy, action):
    tok = tiny_policy.tokenizer
    for tag in SPECIAL_TOKENS:
        assert len(tok.encode(tag)) == 1 and tag in tok.all_special_tokens
    text = format_response("visual_description: a red cube at [35, 15, 17].", action)
    ids = tok.encode(text) + [tok.eos_token_id]  # as generation ends: on the end-of-turn token
    assert tiny_policy.decode(ids) == text


@pytest.mark.parametrize("options", [SamplingOptions(max_new_tokens=16),
                                     SamplingOptions(max_new_tokens=16, temperature=1.0, seed=3),
                                     SamplingOptions(max_new_tokens=16, temperature=0.7, top_p=0.9, seed=4)],
                         ids=["greedy", "sampled", "nucleus"])
def test_logprobs_equal_a_rescoring_forward_pass(tiny_policy, prompt, options):
    gen = tiny_policy.generate(prompt, options)
    with torch.no_grad():
        rescored = tiny_policy.response_logprobs(prompt, gen.token_ids, options.temperature, options.top_p)
    np.testing.assert_allclose(rescored.numpy(), gen.logprobs, atol=1e-4)
    if not options.greedy:  # a seed makes a rollout reproducible
        assert tiny_policy.generate(prompt, options).token_ids == gen.token_ids


def test_identical_logits_after_save_and_load(tiny_policy, prompt, tmp_path):
    inputs = tiny_policy.build_inputs(prompt, response_ids=[5, 6, 7])
    with torch.no_grad():
        before = tiny_policy.model(**inputs).logits
    tiny_policy.save_pretrained(tmp_path)
    reloaded = HFPolicy(HFPolicyConfig(model=str(tmp_path), device="cpu"))
    with torch.no_grad():
        after = reloaded.model(**reloaded.build_inputs(prompt, response_ids=[5, 6, 7])).logits
    assert torch.equal(before, after)


def test_init_is_deterministic(tmp_path):
    a = init_tiny_model(tmp_path / "a", size="xs", seed=1, corpus_samples=200)
    b = init_tiny_model(tmp_path / "b", size="xs", seed=1, corpus_samples=200)
    for name in ("tokenizer.json", "model.safetensors", "config.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    c = init_tiny_model(tmp_path / "c", size="xs", seed=2, corpus_samples=200)
    assert (a / "model.safetensors").read_bytes() != (c / "model.safetensors").read_bytes()


def test_unknown_size_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown size"):
        init_tiny_model(tmp_path, size="xxl")


def test_chat_layout_is_qwens(tiny_policy):
    messages = [{"role": "system", "content": "S"},
                {"role": "user", "content": [{"type": "image"}, {"type": "text", "text": "U"}]}]
    assert tiny_policy.processor.apply_chat_template(messages, add_generation_prompt=True, tokenize=False) == (
        "<|im_start|>system\nS<|im_end|>\n<|im_start|>user\n<|vision_start|><|image_pad|><|vision_end|>U"
        "<|im_end|>\n<|im_start|>assistant\n")


@pytest.mark.parametrize("options", [SamplingOptions(max_new_tokens=12),
                                     SamplingOptions(max_new_tokens=12, temperature=1.0, seed=5)],
                         ids=["greedy", "sampled"])
def test_batched_generation_rows_rescore_like_single_prompts(tiny_policy, options):
    """Rows of different prompt lengths share one generate call (left padding); re-scoring each row's
    tokens on its own, unpadded prompt gives the rollout log-probs back, so PPO ratios start at 1."""
    import random

    from agent_node.tiny_model import sample_dialogue

    rng = random.Random(11)
    prompts = []
    for i, level in enumerate(("low", "high", "low")):
        system, user, _ = sample_dialogue(rng, level)
        prompts.append(Prompt(system, user, np.random.default_rng(i).integers(0, 256, (112, 112, 3), np.uint8)))
    gens = tiny_policy.generate_batch(prompts, options)
    assert len({g.prompt_tokens for g in gens}) > 1          # the rows really were padded
    for prompt, gen in zip(prompts, gens):
        assert gen.token_ids and len(gen.logprobs) == len(gen.token_ids)
        with torch.no_grad():
            rescored = tiny_policy.response_logprobs(prompt, gen.token_ids, options.temperature, options.top_p)
        np.testing.assert_allclose(rescored.numpy(), gen.logprobs, atol=1e-4)
    if options.greedy:   # greedy rows are what each prompt gives alone
        assert [g.token_ids for g in gens] == [tiny_policy.generate(p, options).token_ids for p in prompts]
