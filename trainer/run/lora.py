"""LoRA adapters (peft) on the language model's linear layers, for EPL's policy and PPO's actor and critic:
the lever for a user with one GPU (`era plan --lora-rank R` shows what it saves).

Adapters go on every q, k, v, o, gate, up and down projection of the text decoder, never on the vision
encoder; the base weights freeze, the projector keeps training if it did (ERA trains it), a critic's value
head stays fully trained (it is not part of the backbone). peft injects the adapters into the model in
place, so the backend, the shared-prefix forward and the critic run it unchanged.

A saved folder is always plain: the adapters are folded into the weights, so the agent node, `era eval` and
plain transformers load it like any other. Beside it, the trainable tensors (adapters included) go to
ADAPTER_FILE, from which a resumed run continues exactly: it loads the base model again, adds fresh adapters
and loads them back.
"""
from __future__ import annotations

from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from agent_node.hf_backend import HFPolicy
from era_ros.errors import InputError

TARGETS = ("q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj")
ADAPTER_FILE = "lora_trainable.safetensors"


def add_adapters(policy: HFPolicy, rank: int) -> int:
    """Adapters of rank ``rank`` (alpha = 2 x rank, no dropout) on the text decoder's projections; returns
    the parameters that now train."""
    from peft import LoraConfig, inject_adapter_in_model

    if rank < 1:
        raise InputError(f"lora_rank must be at least 1, not {rank}")
    model = policy.model
    vision = {id(m) for m in policy.family.encoder(model).modules()}
    targets = [name for name, m in model.named_modules()
               if isinstance(m, torch.nn.Linear) and name.rsplit(".", 1)[-1] in TARGETS and id(m) not in vision]
    if not targets:
        raise InputError(f"{policy.cfg.model}: no {', '.join(TARGETS)} layers in the language model for LoRA")
    projector = [p for p in policy.family.projector(model).parameters() if p.requires_grad]
    inject_adapter_in_model(LoraConfig(r=rank, lora_alpha=2 * rank, lora_dropout=0.0, target_modules=targets), model)
    for p in projector:   # peft leaves only the adapters trainable; the projector trains as it did
        p.requires_grad_(True)
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def has_adapters(model: torch.nn.Module) -> bool:
    return any(".lora_A." in name for name, _ in model.named_parameters())


def merged_state_dict(model: torch.nn.Module) -> dict[str, torch.Tensor]:
    """The model's weights under their plain names, each adapter's B A x scale added to its base weight."""
    from peft.tuners.lora import LoraLayer

    deltas = {f"{name}.weight": m.get_delta_weight("default") for name, m in model.named_modules()
              if isinstance(m, LoraLayer)}
    merged = {}
    for key, value in model.state_dict().items():
        if ".lora_" in key:
            continue
        key = key.replace(".base_layer.", ".")
        merged[key] = (value + deltas[key].to(value.dtype)) if key in deltas else value
    return merged


def save_policy(policy: HFPolicy, out_dir: str | Path, weights: dict[str, torch.Tensor] | None = None) -> None:
    """``policy.save_pretrained(out_dir)``, of ``weights`` where given (a sharded model's, gathered); with
    adapters, the merged weights and ADAPTER_FILE instead."""
    if not has_adapters(policy.model):
        policy.save_pretrained(out_dir, state_dict=weights)
        return
    with torch.no_grad():
        policy.model.save_pretrained(out_dir, state_dict=merged_state_dict(policy.model))
    policy.processor.save_pretrained(out_dir)
    trainable = {name: p.detach().contiguous() for name, p in policy.model.named_parameters() if p.requires_grad}
    save_file(trainable, str(Path(out_dir) / ADAPTER_FILE))


def load_trainable(policy: HFPolicy, folder: str | Path) -> None:
    """Put back the adapters and other trainable tensors a LoRA checkpoint saved (after add_adapters)."""
    path = Path(folder) / ADAPTER_FILE
    if not path.is_file():
        raise InputError(f"{folder} has no {ADAPTER_FILE}: it was not written by a LoRA run")
    saved = load_file(str(path), device=str(policy.device))
    params = dict(policy.model.named_parameters())
    trainable = {n for n, p in params.items() if p.requires_grad}
    if set(saved) != trainable:
        raise InputError(f"{path} holds other tensors than this run trains (a different rank or model?): "
                         f"{sorted(set(saved) ^ trainable)[:4]}")
    with torch.no_grad():
        for name, value in saved.items():
            params[name].copy_(value)
