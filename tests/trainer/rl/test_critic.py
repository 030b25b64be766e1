"""The critic: one value per prompt from the last prompt position, zero before training, saved and
loaded back exactly, and fitted by the clipped value loss."""
import random

import numpy as np
import pytest
import torch

from agent_node.policy import Prompt
from trainer.rl.critic import HEAD_FILE, Critic
from trainer.rl.ppo_loss import value_loss


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from agent_node.tiny_model import init_tiny_model

    return init_tiny_model(tmp_path_factory.mktemp("critic") / "xs", size="xs", image_size=56, seed=0)


def prompts(n=2):
    from agent_node.tiny_model import sample_dialogue

    rng = random.Random(5)
    out = []
    for i in range(n):
        system, user, _ = sample_dialogue(rng, ("low", "high")[i % 2])
        out.append(Prompt(system, user, np.random.default_rng(i).integers(0, 256, (56, 56, 3), dtype=np.uint8)))
    return out


def test_untrained_head_says_zero_and_a_fit_moves_it(folder, tmp_path):
    critic = Critic(folder)
    batch = prompts()
    with torch.no_grad():
        assert [critic.value(p).item() for p in batch] == [0.0, 0.0]
    targets = torch.tensor([1.0, -1.0])
    optimizer = torch.optim.AdamW([p for p in critic.parameters() if p.requires_grad], lr=1e-2)
    losses = []
    for _ in range(20):
        values = torch.stack([critic.value(p) for p in batch])
        loss = value_loss(values, values.detach(), targets - values.detach(), clip=0)  # regress on A + V_old
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.1 * losses[0]

    critic.save_pretrained(tmp_path / "critic")
    assert (tmp_path / "critic" / HEAD_FILE).exists()
    again = Critic(tmp_path / "critic")
    with torch.no_grad():
        assert [again.value(p).item() for p in batch] == [critic.value(p).item() for p in batch]


def test_the_first_token_value_is_the_state_value(folder):
    critic = Critic(folder)
    torch.nn.init.normal_(critic.head.weight, std=0.1)
    prompt = prompts(1)[0]
    with torch.no_grad():
        values = critic.token_values(prompt, [5, 6, 7])
        assert values.shape == (3,)
        assert values[0].item() == pytest.approx(critic.value(prompt).item(), abs=1e-5)


def test_the_head_fit_recovers_a_linear_value_of_states_that_differ_little(folder):
    """States shaped like the backbone's (a large shared part, small differences between turns): a tiny
    penalty recovers a linear value of them, a large one shrinks every value to the targets' mean."""
    critic = Critic(folder)
    hidden = critic.head.in_features
    generator = torch.Generator().manual_seed(0)
    states = 3.0 + 0.1 * torch.randn(4 * hidden, hidden, generator=generator)
    targets = states @ torch.randn(hidden, generator=generator) - 2.0
    critic.fit_head(states, targets, ridge=1e-6)
    with torch.no_grad():
        assert critic.head(states).squeeze(-1) == pytest.approx(targets.tolist(), abs=1e-3)
        critic.fit_head(states, targets, ridge=1e9)
        assert critic.head(states).squeeze(-1) == pytest.approx([targets.mean().item()] * len(targets), abs=1e-3)
