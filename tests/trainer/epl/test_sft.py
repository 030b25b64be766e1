"""EPL trainer on the real xs tiny model: label masking, padding, learning, resume, curricula, torchrun."""
import json
import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from agent_node.policy import Prompt
from agent_node.tiny_model import sample_dialogue
from trainer.epl.curriculum import CURRICULA
from trainer.epl.config import EPLConfig
from trainer.epl.sft import IGNORE_INDEX, action_weights, collate, encode_sample, epoch_batches, plan_steps, plot_loss, rank_micro_batches, train
from trainer.epl.sample import ENV_ANCHORED, RAW, TRAJ_AUG, Sample, write_samples
from trainer.run.folder import RunFolder

IMAGE_SIZE = 112
REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    from agent_node.tiny_model import init_tiny_model

    return init_tiny_model(tmp_path_factory.mktemp("epl") / "xs", size="xs", image_size=IMAGE_SIZE, seed=0)


@pytest.fixture(scope="module")
def policy(model_dir):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig

    return HFPolicy(HFPolicyConfig(model=str(model_dir), device="cpu"))


def make_samples(prior: str, n: int, seed: int, text_only: tuple[int, ...] = ()) -> list[Sample]:
    """Low-level agent turns in the paper's prompt and response format (<|think_start|>visual_description:
    ... <|action_start|>[x, y, z, r, p, y, g]<|action_end|>), random camera images; indices in text_only
    get no image."""
    rng, pixels = random.Random(seed), np.random.default_rng(seed)
    samples = []
    for i in range(n):
        system, user, response = sample_dialogue(rng, "low")
        image = None if i in text_only else pixels.integers(0, 256, (IMAGE_SIZE, IMAGE_SIZE, 3), dtype=np.uint8)
        samples.append(Sample(prior, system, user, image, response, level="low", episode_id=f"ep{seed}", step=i))
    return samples


def config(model_dir, out, **overrides) -> EPLConfig:
    return EPLConfig(model=str(model_dir), out=str(out), progress=False, **overrides)


def test_labels_unmask_exactly_the_response_and_its_end_of_turn(policy):
    tok = policy.tokenizer
    for sample in make_samples(TRAJ_AUG, 2, seed=1, text_only=(1,)):
        enc = encode_sample(policy, sample, max_seq_length=8192)
        response_ids = tok.encode(sample.response, add_special_tokens=False) + [tok.eos_token_id]
        length = enc["input_ids"].shape[0]
        unmasked = (enc["labels"] != IGNORE_INDEX).nonzero()[:, 0].tolist()
        assert unmasked == list(range(length - len(response_ids), length))
        assert tok.decode(enc["input_ids"][unmasked], skip_special_tokens=False) == sample.response + "<|im_end|>"
        assert torch.equal(enc["labels"][unmasked], enc["input_ids"][unmasked])
        if sample.image is not None:  # the agent's own layout, image tokens included
            ref = policy.build_inputs(Prompt(sample.system, sample.user, sample.image), response_ids)
            assert torch.equal(enc["input_ids"], ref["input_ids"][0])
            assert (enc["input_ids"] == tok.convert_tokens_to_ids("<|image_pad|>")).sum() == 16
        else:
            assert "pixel_values" not in enc and "<|image_pad|>" not in tok.decode(enc["input_ids"])
    cut = encode_sample(policy, sample, max_seq_length=length - 5)
    assert cut["input_ids"].shape[0] == length - 5 and (cut["labels"] != IGNORE_INDEX).sum() == len(response_ids) - 5


def test_padded_batch_masks_padding_and_matches_each_sample_alone(policy):
    samples = make_samples(TRAJ_AUG, 3, seed=2, text_only=(1,))
    encoded = [encode_sample(policy, s, 8192) for s in samples]
    batch = collate(encoded, policy.tokenizer.pad_token_id)
    lengths = [e["input_ids"].shape[0] for e in encoded]
    assert len(set(lengths)) > 1 and batch["input_ids"].shape == (3, max(lengths))
    assert batch["pixel_values"].shape[0] == 2 * 64 and batch["image_grid_thw"].shape == (2, 3)
    for row, n in enumerate(lengths):
        assert (batch["labels"][row, n:] == IGNORE_INDEX).all() and (batch["attention_mask"][row, n:] == 0).all()
        assert torch.equal(batch["labels"][row, :n], encoded[row]["labels"])
    labels = batch.pop("labels")
    with torch.no_grad():
        logits = policy.model(**batch, use_cache=False).logits
        for row, (enc, n) in enumerate(zip(encoded, lengths)):
            alone = {k: v[None] if v.ndim == 1 else v for k, v in enc.items() if k != "labels"}
            ref = policy.model(**alone, use_cache=False).logits[0]
            keep = labels[row, :n] != IGNORE_INDEX
            torch.testing.assert_close(logits[row, :n][keep], ref[keep], atol=2e-4, rtol=1e-4)


def test_action_weight_covers_the_action_and_its_end_token_and_nothing_else(policy):
    tok = policy.tokenizer
    ids = tuple(tok.convert_tokens_to_ids(t) for t in ("<|action_start|>", "<|action_end|>"))
    samples = make_samples(TRAJ_AUG, 2, seed=4, text_only=(0, 1))
    batch = collate([encode_sample(policy, s, 8192) for s in samples], tok.pad_token_id)
    weights = action_weights(batch["labels"], ids, 7.0)
    for row, sample in enumerate(samples):
        heavy = (weights[row] == 7.0).nonzero()[:, 0]
        action = sample.response.split("<|action_start|>")[1]
        assert tok.decode(batch["input_ids"][row, heavy], skip_special_tokens=False) == action
        assert set(weights[row].unique().tolist()) == {1.0, 7.0}


def _action_nll(model_dir, samples) -> float:
    """Mean NLL of the action tokens (after <|action_start|>, through <|action_end|>) under the model."""
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig

    policy = HFPolicy(HFPolicyConfig(model=str(model_dir), device="cpu"))
    tok = policy.tokenizer
    ids = tuple(tok.convert_tokens_to_ids(t) for t in ("<|action_start|>", "<|action_end|>"))
    batch = collate([encode_sample(policy, s, 8192) for s in samples], tok.pad_token_id)
    labels = batch.pop("labels")
    with torch.no_grad():
        logits = policy.model(**batch, use_cache=False).logits[:, :-1]
    nll = torch.nn.functional.cross_entropy(logits.flatten(0, 1), labels[:, 1:].flatten(), reduction="none")
    heavy = (action_weights(labels[:, 1:], ids, 2.0) == 2.0).flatten()
    return nll[heavy].mean().item()


def test_a_heavier_action_weight_fits_the_action_sooner_and_logs_the_plain_loss(model_dir, tmp_path):
    data = {TRAJ_AUG: make_samples(TRAJ_AUG, 4, seed=5, text_only=(0, 1, 2, 3))}
    results, action_nll = {}, {}
    for weight in (1.0, 10.0):
        out = tmp_path / f"w{weight:g}"
        results[weight] = train(config(model_dir, out, curriculum="traj_aug", lr=3e-3, batch_size=4,
                                       micro_batch_size=4, max_steps=20, save_interval=0, action_weight=weight), data)
        action_nll[weight] = _action_nll(out, data[TRAJ_AUG])
    assert results[1.0].first_loss == pytest.approx(results[10.0].first_loss, rel=1e-6)   # unweighted, same init
    assert action_nll[10.0] < 0.9 * action_nll[1.0], action_nll   # deterministic: without the weight, equal


def test_prompt_grouped_batches_share_their_system_prompt_and_cover_the_epoch():
    rng = random.Random(1)
    prompts = [rng.randrange(12) for _ in range(96)]          # twelve episodes' system prompts
    lengths = [rng.randint(100, 1000) for _ in range(96)]
    batches = epoch_batches(lengths, 0, 0, 8, 1, 0, group_by_length=True, prompts=prompts)
    assert sorted(i for b in batches for i in b) == list(range(96))
    mixed = sum(len({prompts[i] for i in b}) for b in batches)
    random_mix = sum(len({prompts[i] for i in b}) for b in epoch_batches(lengths, 0, 0, 8, 1, 0, group_by_length=True))
    assert mixed <= 2 * len(batches) < random_mix           # a batch spans at most two prompts (a boundary)


def test_max_steps_share_the_steps_in_the_curriculums_proportions():
    stages = CURRICULA["env_anc+traj_aug"]
    assert plan_steps(stages, [5, 10], max_steps=0) == [5, 20]
    assert plan_steps(stages, [5, 10], max_steps=50) == [10, 40]  # same 1:4 proportion


def test_epoch_batches_cover_the_data_group_lengths_and_split_over_processes():
    rng = random.Random(0)
    lengths = [rng.randint(100, 1000) for _ in range(101)]
    for world in (1, 2, 4):
        batches = epoch_batches(lengths, stage=0, epoch=3, batch_size=8, world=world, seed=0, group_by_length=True)
        flat = [i for b in batches for i in b]
        assert sorted(set(flat)) == list(range(101)) and len(flat) == -(-101 // world) * world
        assert all(len(b) % world == 0 for b in batches)
    ungrouped = epoch_batches(lengths, 0, 3, 8, 1, 0, group_by_length=False)
    spread = [max(lengths[i] for i in b) - min(lengths[i] for i in b) for b in batches[:-1]]
    assert sum(spread) < 0.3 * sum(max(lengths[i] for i in b) - min(lengths[i] for i in b) for b in ungrouped[:-1])
    assert epoch_batches(lengths, 0, 4, 8, 1, 0, True) != epoch_batches(lengths, 0, 3, 8, 1, 0, True)
    # 2 processes x 2 micro-batches of 2 = the same 8 samples as 1 process x 4 micro-batches of 2
    one = rank_micro_batches(list(range(8)), rank=0, world=1, micro=2)
    two = rank_micro_batches(list(range(8)), 0, 2, 2) + rank_micro_batches(list(range(8)), 1, 2, 2)
    assert sorted(i for b in one for i in b) == sorted(i for b in two for i in b) and len(two) == 4


def test_missing_prior_is_named(model_dir, tmp_path):
    with pytest.raises(ValueError, match="env_anchored"):
        train(config(model_dir, tmp_path, curriculum="env_anc+raw"), {RAW: make_samples(RAW, 2, 0)})


def test_overfit_loss_falls(model_dir, tmp_path):
    data = {TRAJ_AUG: make_samples(TRAJ_AUG, 4, seed=3, text_only=(2,))}
    result = train(config(model_dir, tmp_path, curriculum="traj_aug", lr=3e-3, batch_size=4, micro_batch_size=4,
                          max_steps=30, save_interval=0), data)
    assert result.steps == 30
    assert result.final_loss < 0.5 * result.first_loss, (result.first_loss, result.final_loss)
    rows = (tmp_path / "loss.csv").read_text().splitlines()
    assert rows[0].startswith("step,stage,priors,epoch,loss") and len(rows) == 31
    assert (tmp_path / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "model.safetensors").is_file() and (tmp_path / "tokenizer.json").is_file()


def test_resume_continues_with_the_same_state_and_losses(model_dir, tmp_path):
    """Two stages (1 + 2 epochs over 8 samples, 4 per step as 2 micro-batches of 2): 6 steps. A run cut at
    step 3 (inside stage 2) and resumed is exact: bit for bit the same later losses, optimizer state and
    final weights as the full run."""
    from safetensors.torch import load_file

    data = {ENV_ANCHORED: make_samples(ENV_ANCHORED, 8, seed=4), TRAJ_AUG: make_samples(TRAJ_AUG, 8, seed=5)}
    common = dict(curriculum="env_anc+traj_aug", batch_size=4, micro_batch_size=2, save_interval=3, lr=2e-3)
    full = train(config(model_dir, tmp_path / "full", **common), data)
    resumed = train(config(model_dir, tmp_path / "resumed", resume=str(tmp_path / "full" / "checkpoint-3"),
                           **common), data)
    assert full.steps == resumed.steps == 6

    def rows(run):  # without elapsed_s
        return [line.split(",")[:-1] for line in (tmp_path / run / "loss.csv").read_text().splitlines()[1:]]

    assert [(r[1], r[2], r[3]) for r in rows("full")] == [("1", "env_anchored", "1")] * 2 + [
        ("2", "traj_aug", "1")] * 2 + [("2", "traj_aug", "2")] * 2
    assert rows("resumed") == rows("full")  # steps 1-3 carried over from the checkpoint, 4-6 trained again
    a, b = (torch.load(tmp_path / run / "checkpoint-6" / "trainer_state.pt", weights_only=False)
            for run in ("full", "resumed"))
    assert a["scheduler"] == b["scheduler"] and (a["stage"], a["stage_step"]) == (b["stage"], b["stage_step"]) == (1, 4)
    for sa, sb in zip(a["optimizer"]["state"].values(), b["optimizer"]["state"].values()):
        assert int(sa["step"]) == int(sb["step"]) == 4
        assert torch.equal(sa["exp_avg"], sb["exp_avg"]) and torch.equal(sa["exp_avg_sq"], sb["exp_avg_sq"])
    weights = [load_file(tmp_path / run / "model.safetensors") for run in ("full", "resumed")]
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])
    assert sorted(p.name for p in (tmp_path / "full").glob("checkpoint-*")) == ["checkpoint-3", "checkpoint-6"]


def test_loss_plot_draws_each_stage_in_its_own_colour(tmp_path):
    from PIL import Image

    rows = [{"step": s, "stage": 1 if s <= 3 else 2, "priors": "env_anchored" if s <= 3 else "traj_aug",
             "loss": 7.0 - 0.5 * s} for s in range(1, 9)]
    plot_loss(RunFolder(tmp_path), rows)
    image = np.asarray(Image.open(tmp_path / "loss.png").convert("RGB")).astype(int)
    assert image.shape == (360, 640, 3)
    for colour in ((31, 119, 180), (255, 127, 14)):  # matplotlib's first two cycle colours: stage 1, stage 2
        assert (np.abs(image - colour).sum(-1) < 30).sum() > 100, colour


def test_time_budget_stops_with_a_checkpoint_and_latest_resumes(model_dir, tmp_path):
    data = {RAW: make_samples(RAW, 4, seed=7)}
    common = dict(curriculum="raw", batch_size=4, micro_batch_size=4, save_interval=0)
    cut = train(config(model_dir, tmp_path, time_budget_s=1e-6, **common), data)
    assert cut.stopped_early and cut.steps == 1 and (tmp_path / "checkpoint-1" / "model.safetensors").is_file()
    done = train(config(model_dir, tmp_path, resume="latest", **common), data)
    assert not done.stopped_early and done.steps == 2 and done.samples == 4
    assert len((tmp_path / "loss.csv").read_text().splitlines()) == 3


def torchrun_epl(data_path, out, *flags) -> dict:
    """`era train epl` under torchrun with 2 processes (one thread each); its --json result."""
    run = subprocess.run([str(Path(sys.executable).with_name("torchrun")), "--nproc_per_node", "2",
                          "--master_port", str(random.Random().randint(20000, 40000)), "-m", "trainer.commands.train",
                          "--data", str(data_path), "--no-progress", "--json", "--out", str(out), *flags],
                         cwd=REPO, env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True,
                         timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_torchrun_two_processes_match_one(model_dir, tmp_path):
    """Same command under torchrun with 2 processes: same global batches, so the same losses as 1 process."""
    data = {TRAJ_AUG: make_samples(TRAJ_AUG, 8, seed=6)}
    path = tmp_path / "data.jsonl"
    write_samples(path, data)
    one = train(config(model_dir, tmp_path / "one", curriculum="traj_aug", batch_size=4, micro_batch_size=2,
                       max_steps=3), data)
    two = torchrun_epl(path, tmp_path / "two", "--model", str(model_dir), "--curriculum", "traj_aug", "--batch-size",
                       "4", "--micro-batch-size", "2", "--max-steps", "3")
    assert two["world_size"] == 2 and two["steps"] == 3 and two["samples"] == 12 and two["strategy"] == "ddp"
    assert two["final_loss"] == pytest.approx(one.final_loss, rel=1e-4)
    assert (tmp_path / "two" / "model.safetensors").is_file()


def test_fsdp_over_two_processes_matches_one_holds_half_the_weights_each_and_resumes_under_ddp(model_dir, tmp_path):
    """FSDP2 shards (gloo on this CPU): the losses of one process within bf16 rounding (FSDP computes with
    bf16 copies of every weight, norms included), half the parameter bytes a process, and a checkpoint that
    a DDP run resumes (the optimizer state is saved by parameter name, in full)."""
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig

    data = {TRAJ_AUG: make_samples(TRAJ_AUG, 8, seed=6)}
    path = tmp_path / "data.jsonl"
    write_samples(path, data)
    common = ["--model", str(model_dir), "--curriculum", "traj_aug", "--batch-size", "4", "--micro-batch-size", "1",
              "--max-steps", "4", "--save-interval", "2", "--bf16", "on"]
    one = train(config(model_dir, tmp_path / "one", curriculum="traj_aug", batch_size=4, micro_batch_size=1,
                       max_steps=4, save_interval=2, bf16="on"), data)
    fsdp = torchrun_epl(path, tmp_path / "fsdp", *common, "--strategy", "fsdp")
    assert fsdp["strategy"] == "fsdp" and fsdp["steps"] == 4
    assert fsdp["final_loss"] == pytest.approx(one.final_loss, rel=2e-2)
    assert 0.45 <= fsdp["param_bytes"] / one.param_bytes <= 0.55
    resumed = torchrun_epl(path, tmp_path / "fsdp", *common, "--strategy", "ddp", "--resume",
                           str(tmp_path / "fsdp" / "checkpoint-2"))
    assert resumed["strategy"] == "ddp" and resumed["final_loss"] == pytest.approx(fsdp["final_loss"], rel=2e-2)
    saved = HFPolicy(HFPolicyConfig(model=str(tmp_path / "fsdp"), device="cpu")).model.state_dict()
    start = HFPolicy(HFPolicyConfig(model=str(model_dir), device="cpu")).model.state_dict()
    assert saved.keys() == start.keys() and any(not torch.equal(saved[k], start[k]) for k in saved)
