"""The two task suites by level name; imported lazily so a process pays only for the suite it runs."""
from __future__ import annotations

from era_ros.contract.messages import HIGH, LOW

SUITES = (LOW, HIGH)


def make_simulator(suite: str, image_size: int = 500, seed: int = 0):
    if image_size < 8:
        raise ValueError(f"image_size must be at least 8 pixels, got {image_size}")
    if suite == LOW:
        from sim_node.low_level.sim import LowLevelSim
        return LowLevelSim(image_size=image_size, seed=seed)
    if suite == HIGH:
        from sim_node.high_level.sim import HighLevelSim
        return HighLevelSim(image_size=image_size, seed=seed)
    raise ValueError(f"suite must be '{LOW}' or '{HIGH}', got '{suite}'")
