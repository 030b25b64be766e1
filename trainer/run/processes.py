"""Data parallelism under torchrun, shared by EPL and PPO: each process's place in the job, the reductions
the training loops need, and the RNG states an exact resume restores per process.

Outside torchrun everything here is a no-op on a world of one, so the loops have no second code path.
"""
from __future__ import annotations

import os
import random
from dataclasses import dataclass

import numpy as np
import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Processes:
    """This process's place in a torchrun job (rank 0 of 1 outside torchrun) and the device it trains on."""
    rank: int
    world: int
    device: str
    use_cuda: bool

    @property
    def main(self) -> bool:
        return self.rank == 0

    def all_sum(self, *values: float) -> list[float]:
        t = torch.tensor(values, dtype=torch.float64, device=self.device)
        if self.world > 1:
            dist.all_reduce(t)
        return t.tolist()

    def gather(self, obj) -> list:
        """Every process's ``obj``, in rank order (picklable objects; small ones: they travel through the
        process group)."""
        if self.world == 1:
            return [obj]
        out = [None] * self.world
        dist.all_gather_object(out, obj)
        return out

    def sum_gradients(self, params) -> None:
        """Add up the gradients of all processes, so each steps with the gradient of the whole batch. A
        process whose share of a mini-batch was empty takes part with zeros."""
        if self.world == 1:
            return
        for p in params:
            if p.grad is None:
                p.grad = torch.zeros_like(p)
            dist.all_reduce(p.grad)

    def finish(self) -> None:
        if self.world > 1:
            dist.barrier()
            dist.destroy_process_group()


def init_processes(device: str = "auto", num_threads: int = 0) -> Processes:
    """Join torchrun's process group, if there is one, and give each process of a node its share of the
    cores: N processes that each took every core would oversubscribe them."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    local_world = int(os.environ.get("LOCAL_WORLD_SIZE", "1"))
    use_cuda = torch.cuda.is_available() if device == "auto" else device.startswith("cuda")
    if world > 1:
        device = f"cuda:{local_rank}" if use_cuda else "cpu"
        if use_cuda:
            torch.cuda.set_device(device)
        if not dist.is_initialized():
            dist.init_process_group("nccl" if use_cuda else "gloo")
    else:
        device = ("cuda" if use_cuda else "cpu") if device == "auto" else device
    torch.set_flush_denormal(True)  # denormal floats make a CPU AdamW step orders of magnitude slower
    torch.set_num_threads(num_threads or max(1, len(os.sched_getaffinity(0)) // local_world))
    return Processes(rank=rank, world=world, device=device, use_cuda=use_cuda)


def native_bf16(device: str) -> bool:
    """Whether bf16 autocast computes in bf16 here, so it is faster than float32: a CUDA GPU that supports
    it, or a CPU with bf16 instructions (AVX512_BF16 or AMX). Without them a CPU emulates bf16, and a
    training step took 20-30 times as long as in float32 (an AMD EPYC with AVX2 only, docs/models.md)."""
    if device.startswith("cuda"):
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    # not Linux (no /proc/cpuinfo): leave bf16 to the user (`on`)
    return bool(set((cpu_info("flags") or "").split()) & {"avx512_bf16", "amx_bf16"})


def cpu_info(field: str) -> str | None:
    """The first value of ``field`` in /proc/cpuinfo ("model name", "flags"); None where there is none."""
    try:
        with open("/proc/cpuinfo") as f:
            return next((line.split(":", 1)[1].strip() for line in f if line.split(":")[0].strip() == field), None)
    except OSError:
        return None


def rng_state() -> dict:
    """Every generator's state in types torch.load(weights_only=True) reads back: numpy's uint32 key as an
    int64 tensor (uint32 tensors do not survive all_gather_object between processes)."""
    name, keys, pos, has_gauss, gauss = np.random.get_state()
    state = {"python": random.getstate(),
             "numpy": (name, torch.from_numpy(keys.astype(np.int64)), pos, has_gauss, gauss),
             "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state()
    return state


def set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    name, keys, pos, has_gauss, gauss = state["numpy"]
    np.random.set_state((name, keys.numpy().astype(np.uint32), pos, has_gauss, gauss))
    torch.set_rng_state(state["torch"])
    if "cuda" in state:
        torch.cuda.set_rng_state(state["cuda"])
