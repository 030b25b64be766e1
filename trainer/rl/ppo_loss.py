"""The PPO objectives of ERA's turn-level optimisation, as the seed writes them, on one mini-batch of turns.

Policy: per token, the ratio rho = pi_theta(y_ti | x_t) / pi_old(y_ti | x_t) against the log-probs the
rollout recorded, clipped to 1 +- eps, times the turn's advantage A_t (shared by every token of y_t);
averaged over the |y_t| tokens of a response, then over the turns, as in the paper's equation. The
batch-wide token mean (every token weighs the same, so long responses weigh more) is an option.
Value: 1/2 (V(x_t) - sg(A_t + V_old(x_t)))^2, with PPO's value clipping of V around V_old (range 0.5).
The entropy bonus and the optional KL to the EPL reference act on the same tokens.

Inputs are lists with one 1-D tensor per turn (responses differ in length); the functions return the
loss and the statistics the metrics CSV reports.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch


@dataclass
class PolicyLossStats:
    clip_fraction: float    # share of tokens where the clip binds: the clipped term is the smaller, no gradient
    approx_kl: float        # mean of (rho - 1) - log rho, an unbiased estimate of KL(old || new)


def _turn_mean(per_token: Sequence[torch.Tensor], token_mean: bool) -> torch.Tensor:
    if token_mean:
        return torch.cat(list(per_token)).mean()
    return torch.stack([t.mean() for t in per_token]).mean()


def policy_loss(new_logprobs: Sequence[torch.Tensor], old_logprobs: Sequence[torch.Tensor],
                advantages: Sequence[torch.Tensor], clip: float = 0.2,
                token_mean: bool = False) -> tuple[torch.Tensor, PolicyLossStats]:
    """Negative clipped surrogate. ``advantages[t]`` holds one advantage per token of turn t: the turn's
    A_t repeated for turn-level GAE, a per-token one for the token- and bi-level estimators."""
    objective, clipped, kl = [], [], []
    for new, old, adv in zip(new_logprobs, old_logprobs, advantages, strict=True):
        log_ratio = new - old.detach()
        ratio = log_ratio.exp()
        objective.append(torch.min(ratio * adv, ratio.clamp(1 - clip, 1 + clip) * adv))
        # The clip binds where the ratio left [1 - eps, 1 + eps] on the side the advantage pushes it to;
        # on the other side the unclipped term is the smaller one and its gradient flows.
        clipped.append((((ratio > 1 + clip) & (adv > 0)) | ((ratio < 1 - clip) & (adv < 0))).float().detach())
        kl.append(((ratio - 1) - log_ratio).detach())
    loss = -_turn_mean(objective, token_mean)
    return loss, PolicyLossStats(clip_fraction=float(torch.cat(clipped).mean()),
                                 approx_kl=float(torch.cat(kl).mean()))


def value_loss(values: torch.Tensor, old_values: torch.Tensor, advantages: torch.Tensor,
               clip: float = 0.5) -> torch.Tensor:
    """1/2 (V - R)^2 with R = sg(A + V_old), the larger of the clipped and unclipped errors (PPO's value
    clipping keeps V within ``clip`` of V_old); one value per turn. ``clip`` <= 0 turns clipping off."""
    target = (advantages + old_values).detach()
    error = (values - target) ** 2
    if clip > 0:
        clipped = old_values.detach() + (values - old_values.detach()).clamp(-clip, clip)
        error = torch.max(error, (clipped - target) ** 2)
    return 0.5 * error.mean()


def entropy(logits: Sequence[torch.Tensor], token_mean: bool = False) -> torch.Tensor:
    """Mean entropy of the next-token distributions a response was sampled from (logits per turn:
    |y_t| x vocabulary, already divided by the sampling temperature)."""
    per_token = []
    for lg in logits:
        logp = lg.float().log_softmax(-1)
        per_token.append(-(logp.exp() * logp).sum(-1))
    return _turn_mean(per_token, token_mean)


def kl_to_reference(new_logprobs: Sequence[torch.Tensor], ref_logprobs: Sequence[torch.Tensor],
                    token_mean: bool = False) -> torch.Tensor:
    """The low-variance estimator exp(r) - 1 - r of KL(new || ref), r = log ref - log new, per token."""
    per_token = []
    for new, ref in zip(new_logprobs, ref_logprobs, strict=True):
        r = ref.detach() - new
        per_token.append(r.exp() - 1 - r)
    return _turn_mean(per_token, token_mean)
