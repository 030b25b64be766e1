"""The Hugging Face backend on folders laid out like real Qwen2.5-VL checkpoints: the code path a GPU user
takes with Qwen2.5-VL-3B-Instruct, exercised on the tiny model."""
import json
import shutil

import pytest
import torch
from transformers.generation.logits_process import TemperatureLogitsWarper, TopPLogitsWarper

import agent_node.tiny_model as tiny_model
from agent_node.families import QWEN
from agent_node.hf_backend import CheckpointError, HFPolicy, HFPolicyConfig
from agent_node.policy import SamplingOptions, sampling_logprobs
from era_ros.agent_framework.response import SPECIAL_TOKENS, format_response


def test_missing_folder_names_the_fix(tmp_path):
    with pytest.raises(CheckpointError, match="era model init"):
        HFPolicy(HFPolicyConfig(model=str(tmp_path / "nope")))


@pytest.mark.parametrize("train_merger", [False, True])
def test_freeze_vision(tiny_model_dir, train_merger):
    policy = HFPolicy(HFPolicyConfig(model=str(tiny_model_dir), device="cpu"))
    visual = policy.model.model.visual
    frozen = policy.freeze_vision(train_merger=train_merger)
    merger = sum(p.numel() for p in visual.merger.parameters())
    assert frozen == sum(p.numel() for p in visual.parameters()) - (merger if train_merger else 0)
    assert all(p.requires_grad == train_merger for p in visual.merger.parameters())
    assert all(p.requires_grad for p in policy.model.model.language_model.parameters())


def test_freeze_vision_from_config_keeps_text_gradients(tiny_model_dir, prompt):
    policy = HFPolicy(HFPolicyConfig(model=str(tiny_model_dir), device="cpu", freeze_vision=True))
    ids = policy.generate(prompt, SamplingOptions(max_new_tokens=4)).token_ids
    policy.response_logprobs(prompt, ids).sum().backward()
    assert all(p.grad is None for p in policy.model.model.visual.parameters())
    assert policy.model.model.language_model.embed_tokens.weight.grad is not None


def test_hub_layout_folder_loads(tiny_model_dir, tmp_path, prompt):
    """Hub checkpoints keep the image processor in preprocessor_config.json and the template in
    chat_template.json, name Qwen's processor class (whose video processor needs torchvision) and leave the
    image token unnamed in the tokenizer config."""
    folder = shutil.copytree(tiny_model_dir, tmp_path / "hub")
    image_processor = json.loads((folder / "processor_config.json").read_text())["image_processor"]
    image_processor.update(processor_class="Qwen2_5_VLProcessor", min_pixels=3136, max_pixels=12845056)
    del image_processor["size"]
    (folder / "preprocessor_config.json").write_text(json.dumps(image_processor))
    tokenizer_config = json.loads((folder / "tokenizer_config.json").read_text())
    del tokenizer_config["image_token"]
    tokenizer_config["processor_class"] = "Qwen2_5_VLProcessor"
    (folder / "tokenizer_config.json").write_text(json.dumps(tokenizer_config))
    template = (folder / "chat_template.jinja").read_text()
    (folder / "chat_template.json").write_text(json.dumps({"chat_template": template}))
    (folder / "processor_config.json").unlink()
    (folder / "chat_template.jinja").unlink()
    policy = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    inputs = policy.build_inputs(prompt)
    assert inputs["image_grid_thw"].tolist() == [[1, 8, 8]]  # 112 px within Qwen's pixel limits
    assert policy.generate(prompt, SamplingOptions(max_new_tokens=3)).prompt_tokens == inputs["input_ids"].shape[1]


def test_era_tokens_added_to_a_checkpoint_without_them(tmp_path, monkeypatch, prompt):
    """A stock Qwen model has no ERA tags: they are added as special tokens and the embeddings grown."""
    monkeypatch.setattr(tiny_model, "SPECIAL_TOKENS", tiny_model.QWEN_TOKENS)
    folder = tiny_model.init_tiny_model(tmp_path / "stock", size="xs", corpus_samples=200)
    rows = json.loads((folder / "config.json").read_text())["text_config"]["vocab_size"]
    policy = HFPolicy(HFPolicyConfig(model=str(folder), device="cpu"))
    tok = policy.tokenizer
    assert all(len(tok.encode(tag)) == 1 for tag in SPECIAL_TOKENS)
    assert policy.model.get_input_embeddings().num_embeddings == rows + len(SPECIAL_TOKENS) == len(tok)
    text = format_response("thought", "[1, 'find a Apple']")
    assert policy.decode(tok.encode(text)) == text
    policy.generate(prompt, SamplingOptions(max_new_tokens=3))


@pytest.mark.parametrize("temperature,top_p", [(1.0, 1.0), (0.7, 1.0), (0.7, 0.9), (1.3, 0.5)])
def test_sampling_logprobs_match_transformers_warpers(temperature, top_p):
    logits = torch.randn(5, 300, generator=torch.Generator().manual_seed(0)) * 4
    ids = torch.arange(5) * 7
    warped = TopPLogitsWarper(top_p)(None, TemperatureLogitsWarper(temperature)(None, logits.clone()))
    expected = warped.log_softmax(-1).gather(-1, ids[:, None])[:, 0]
    torch.testing.assert_close(sampling_logprobs(logits, ids, temperature, top_p), expected)


def test_greedy_scores_under_the_model_distribution():
    logits = torch.randn(3, 50, generator=torch.Generator().manual_seed(1))
    ids = logits.argmax(-1)
    torch.testing.assert_close(sampling_logprobs(logits, ids, temperature=0.0, top_p=0.5),
                               logits.log_softmax(-1).gather(-1, ids[:, None])[:, 0])


@pytest.mark.parametrize("temperature", [0.0, 1.0])
def test_a_model_leaning_to_image_placeholders_never_samples_one_and_rescores_what_it_sampled(
        tiny_model_dir, prompt, temperature):
    """What happened in a demo's PPO step: a barely trained model sampled <|image_pad|>, and re-scoring the
    response failed (image tokens 17, features 16). Here the model is pushed hard towards the vision tokens."""
    policy = HFPolicy(HFPolicyConfig(model=str(tiny_model_dir), device="cpu"))
    assert len(policy.suppressed) == len(QWEN.vision_tokens)
    with torch.no_grad():
        policy.model.lm_head.weight[policy.suppressed] = policy.model.lm_head.weight.abs().max() * 50
    g = policy.generate(prompt, SamplingOptions(max_new_tokens=12, temperature=temperature, seed=0))
    assert len(g.token_ids) > 0 and not set(g.token_ids) & set(policy.suppressed)
    with torch.no_grad():
        rescored = policy.response_logprobs(prompt, g.token_ids, temperature)
    torch.testing.assert_close(rescored, torch.tensor(g.logprobs), atol=1e-4, rtol=1e-4)
