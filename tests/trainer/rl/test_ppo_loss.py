"""The PPO objectives against a direct evaluation of the seed's formulas."""
import math

import pytest
import torch

from trainer.rl.advantages import turn_advantages_per_token
from trainer.rl.ppo_loss import entropy, kl_to_reference, policy_loss, value_loss


def batch(seed=0, lengths=(3, 1, 5)):
    g = torch.Generator().manual_seed(seed)
    old = [-torch.rand(n, generator=g) * 3 for n in lengths]
    new = [o + (torch.rand(n, generator=g) - 0.5) for o, n in zip(old, lengths)]   # ratios e^-0.5 .. e^0.5
    adv = torch.tensor([1.5, -0.7, 0.3])
    return new, old, adv


def test_policy_loss_is_the_papers_formula():
    new, old, adv = batch()
    per_token = turn_advantages_per_token(adv.tolist(), [len(o) for o in old])
    loss, stats = policy_loss(new, old, [torch.tensor(a) for a in per_token], clip=0.2)
    turns, clipped, n = [], 0, 0
    for y_new, y_old, a in zip(new, old, adv.tolist()):
        terms = []
        for lp, lq in zip(y_new.tolist(), y_old.tolist()):
            rho = math.exp(lp - lq)
            terms.append(min(rho * a, min(max(rho, 0.8), 1.2) * a))
            clipped += (rho > 1.2 and a > 0) or (rho < 0.8 and a < 0)   # the clipped term is the smaller
            n += 1
        turns.append(sum(terms) / len(terms))                 # (1/|y_t|) sum_i
    assert loss.item() == pytest.approx(-sum(turns) / len(turns), abs=1e-6)   # mean over turns
    assert 0 < clipped < n and stats.clip_fraction == pytest.approx(clipped / n)


def test_where_the_ratio_clip_binds_the_token_has_no_gradient():
    old = torch.zeros(4)
    # ratios e^0.5 and e^-0.5 outside [0.8, 1.2]: with A > 0 the high one binds, with A < 0 the low one
    new = torch.tensor([0.5, -0.5, 0.5, -0.5], requires_grad=True)
    adv = torch.tensor([1.0, 1.0, -1.0, -1.0])
    loss, stats = policy_loss([new], [old], [adv], clip=0.2)
    loss.backward()
    binds = torch.tensor([True, False, False, True])
    assert torch.all(new.grad[binds] == 0) and torch.all(new.grad[~binds] != 0), new.grad
    assert stats.clip_fraction == 0.5


def test_token_mean_weighs_every_token_alike():
    new, old, adv = batch()
    per_token = [torch.full_like(o, float(a)) for o, a in zip(old, adv)]
    loss, _ = policy_loss(new, old, per_token, token_mean=True)
    rho = torch.cat(new).sub(torch.cat(old)).exp()
    a = torch.cat(per_token)
    assert loss.item() == pytest.approx(-torch.min(rho * a, rho.clamp(0.8, 1.2) * a).mean().item(), abs=1e-6)


def test_ratios_start_at_one_and_nothing_is_clipped():
    _, old, adv = batch()
    per_token = turn_advantages_per_token(adv.tolist(), [len(o) for o in old])
    loss, stats = policy_loss([o.clone() for o in old], old, [torch.tensor(a) for a in per_token])
    assert stats.clip_fraction == 0 and stats.approx_kl == pytest.approx(0, abs=1e-7)
    assert loss.item() == pytest.approx(-adv.mean().item(), abs=1e-6)


def test_value_loss_is_the_clipped_regression_to_a_plus_v_old():
    values = torch.tensor([0.0, 2.0, -1.0])
    old = torch.tensor([0.2, 1.0, -1.1])
    adv = torch.tensor([1.0, 0.5, -0.4])
    # targets A + V_old = [1.2, 1.5, -1.5]; V clipped to V_old +- 0.5 = [0.0, 1.5, -1.0]
    unclipped = [(0.0 - 1.2) ** 2, (2.0 - 1.5) ** 2, (-1.0 + 1.5) ** 2]
    clipped = [(0.0 - 1.2) ** 2, (1.5 - 1.5) ** 2, (-1.0 + 1.5) ** 2]
    expected = 0.5 * sum(max(u, c) for u, c in zip(unclipped, clipped)) / 3
    assert value_loss(values, old, adv, clip=0.5).item() == pytest.approx(expected)
    assert value_loss(values, old, adv, clip=0).item() == pytest.approx(0.5 * sum(unclipped) / 3)


def test_where_the_value_clip_binds_the_loss_is_the_clipped_error_and_has_no_gradient():
    # V jumped from V_old = 0 onto its target 1: unclipped error 0, V clipped to 0.5 leaves 0.25
    values = torch.tensor([1.0, 0.3], requires_grad=True)
    old, adv = torch.tensor([0.0, 0.0]), torch.tensor([1.0, 1.0])
    loss = value_loss(values, old, adv, clip=0.5)
    assert loss.item() == pytest.approx(0.5 * (0.25 + 0.49) / 2)
    assert value_loss(values, old, adv, clip=0).item() == pytest.approx(0.5 * (0.0 + 0.49) / 2)
    loss.backward()
    assert values.grad[0] == 0 and values.grad[1] != 0


def test_entropy_and_kl_by_hand():
    uniform = torch.zeros(2, 4)                        # two tokens, 4-way uniform: entropy log 4 each
    assert entropy([uniform]).item() == pytest.approx(math.log(4))
    same = [torch.tensor([-1.0, -2.0])]
    assert kl_to_reference(same, same).item() == pytest.approx(0.0)
    r = -0.5                                           # log ref - log new
    assert kl_to_reference([torch.tensor([0.0])], [torch.tensor([r])]).item() == pytest.approx(math.exp(r) - 1 - r)
