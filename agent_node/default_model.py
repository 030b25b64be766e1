"""The embedded models, built offline on first use under ERA_HOME (~/.cache/era) and reused afterwards: the
tiny Qwen2.5-VL-architecture default that runs where no model is named (seconds to build), and the
pretrained one (SmolLM2-135M-Instruct in a SmolVLM folder, half a minute). The agent node, the commands and
the benchmarks take them from here."""
from __future__ import annotations

import json
import os
from pathlib import Path


def era_home() -> Path:
    return Path(os.environ.get("ERA_HOME", Path.home() / ".cache" / "era"))


def default_model_dir(size: str = "s", image_size: int = 112) -> Path:
    """The folder of the embedded default of this size preset, built if it is not there yet."""
    from agent_node.tiny_model import init_tiny_model

    path = era_home() / "models" / (f"tiny-{size}" if image_size == 112 else f"tiny-{size}-{image_size}px")
    if not (path / "config.json").exists():
        init_tiny_model(path, size=size, image_size=image_size)
    return path


def pretrained_model_dir(base: str = "smollm2-135m") -> Path:
    """The folder of the pretrained default, built if it is not there yet, or again if it was built before
    the ERA tags became text (its config lacks era_tags: text)."""
    from agent_node.pretrained_model import init_pretrained_model

    path = era_home() / "models" / base
    config = path / "config.json"
    if not config.exists() or json.loads(config.read_text()).get("era_tags") != "text":
        init_pretrained_model(path, base=base)
    return path
