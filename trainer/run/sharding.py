"""The two ways EPL spreads a model over torchrun's processes: DDP, a whole copy on each (for models that
fit), and FSDP2 (`torch.distributed.fsdp.fully_shard`), which keeps 1/N of the weights, gradients and AdamW
state on each process and gathers one block at a time for compute (for models that do not: Qwen2.5-VL-3B's
EPL needs 87 GiB a GPU under DDP on two, 47 under FSDP; `era plan`).

FSDP's units are the model's own blocks (HF's `_no_split_modules`: decoder layers, ViT blocks), the root
holding the embeddings and the head. Mixed precision: float32 shards, bf16 gathered for compute where bf16 is
native, float32 gradient reduction. Checkpoints stay plain `save_pretrained` folders, gathered on rank 0, and
the optimizer state is saved by parameter name in full, so a run resumes under either strategy.
"""
from __future__ import annotations

from contextlib import contextmanager

import torch
from torch.distributed.checkpoint.state_dict import (StateDictOptions, get_model_state_dict, get_optimizer_state_dict,
                                                     set_optimizer_state_dict)
from torch.distributed.fsdp import FSDPModule, MixedPrecisionPolicy, fully_shard
from torch.nn.parallel import DistributedDataParallel

STRATEGIES = ("ddp", "fsdp")
FULL = StateDictOptions(full_state_dict=True, cpu_offload=True)


def shard(model: torch.nn.Module, bf16: bool) -> int:
    """Shard ``model`` in place over the process group; returns how many blocks became units."""
    policy = MixedPrecisionPolicy(param_dtype=torch.bfloat16 if bf16 else torch.float32, reduce_dtype=torch.float32)
    blocks = set(getattr(model, "_no_split_modules", None) or ())
    units = [m for m in model.modules() if type(m).__name__ in blocks]
    for unit in units:
        fully_shard(unit, mp_policy=policy)
    fully_shard(model, mp_policy=policy)
    return len(units)


def is_sharded(model: torch.nn.Module) -> bool:
    return isinstance(model, FSDPModule)


@contextmanager
def no_gradient_sync(forward: torch.nn.Module):
    """The micro-batches before the last one of a step keep their gradients local (DDP's no_sync, FSDP's
    set_requires_gradient_sync(False) on the sharded model the forward runs); the last one reduces them all."""
    model = getattr(forward, "model", None)
    if isinstance(forward, DistributedDataParallel):
        with forward.no_sync():
            yield
    elif model is not None and is_sharded(model):
        model.set_requires_gradient_sync(False)
        try:
            yield
        finally:
            model.set_requires_gradient_sync(True)
    else:
        yield


def local_bytes(model: torch.nn.Module) -> int:
    """Bytes of the parameters this process holds (its shards under FSDP)."""
    return sum((p.to_local() if hasattr(p, "to_local") else p).nbytes for p in model.parameters())


def full_weights(model: torch.nn.Module) -> dict[str, torch.Tensor] | None:
    """The whole model's weights on rank 0 (a collective under FSDP: every rank calls it); None where the
    model is not sharded and its own state_dict serves."""
    return get_model_state_dict(model, options=FULL) if is_sharded(model) else None


def optimizer_state(model: torch.nn.Module, optimizer: torch.optim.Optimizer) -> dict:
    """The optimizer's state by parameter name, in full on rank 0 (a collective under FSDP)."""
    return get_optimizer_state_dict(model, optimizer, options=FULL)


def load_optimizer_state(model: torch.nn.Module, optimizer: torch.optim.Optimizer, state: dict) -> None:
    """Load what optimizer_state saved, under either strategy (every rank holds the full state)."""
    set_optimizer_state_dict(model, optimizer, state, options=StateDictOptions(full_state_dict=True))


def norm_value(norm: torch.Tensor) -> float:
    """clip_grad_norm_'s total norm as a number (a DTensor under FSDP)."""
    return (norm.full_tensor() if hasattr(norm, "full_tensor") else norm).item()
