"""One tiny model for the whole session: building it (tokenizer training included) costs far more than
loading it, so tests load the shared folder instead of building their own."""

import numpy as np
import pytest
import torch

from agent_node.policy import Prompt

IMAGE_SIZE = 112


@pytest.fixture(scope="session")
def tiny_model_dir(tmp_path_factory):
    from agent_node.tiny_model import init_tiny_model

    torch.set_flush_denormal(True)
    return init_tiny_model(tmp_path_factory.mktemp("tiny") / "xs", size="xs", image_size=IMAGE_SIZE, seed=0)


@pytest.fixture(scope="session")
def tiny_policy(tiny_model_dir):
    from agent_node.hf_backend import HFPolicy, HFPolicyConfig

    return HFPolicy(HFPolicyConfig(model=str(tiny_model_dir), device="cpu"))


@pytest.fixture(scope="session", params=["low", "high"])
def prompt(request):
    """A real prompt of each level (the agent's system and user prompt layout) with a camera-sized image."""
    import random

    from agent_node.tiny_model import sample_dialogue

    system, user, _ = sample_dialogue(random.Random(7), request.param)
    image = np.random.default_rng(7).integers(0, 256, (IMAGE_SIZE, IMAGE_SIZE, 3), dtype=np.uint8)
    return Prompt(system, user, image)
