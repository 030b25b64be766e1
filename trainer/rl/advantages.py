"""Advantage estimators for multi-turn agent PPO: ERA's turn-level GAE and the two it is compared with.

Turn-level (the paper's, section "Turn-level Policy Optimization"): a whole response is one action, the
critic gives one value V(x_t) per turn from the state input alone, and
    delta_t = r_t + gamma V(x_{t+1}) - V(x_t),   A_t = sum_l (gamma lambda)^l delta_{t+l},
with the terminal bootstrap V(x_{T+1}) = 0. A_t is shared by every token of the response.

Token-level (RLHF-style, as verl's GAE): every response token is a step with its own value V_{t,i} (the
value before token i of turn t), the turn's reward sits on its last token, and one GAE runs over the tokens
of all turns in order. Between two tokens of one response the discount and lambda are the token-level
ones (``token_gamma``, ``token_lam``; 1 and 1 by default, as verl's), from a turn's last token to the next
turn's first token the turn-level ones:
    delta_k = r_k + d_k V_{k+1} - V_k,   A_k = delta_k + d_k l_k A_{k+1},
with (d_k, l_k) the pair of the step from token k to token k+1.

Bi-level (VAGEN's, "bi_level_gae" in its verl trainer): a turn-level GAE over the turns' boundary values,
which VAGEN takes at each response's last token, B_t = V_{t,n_t},
    delta_t = r_t + gamma B_{t+1} - B_t,   A_t = sum_l (gamma lambda)^l delta_{t+l},
puts A_t on the last token of turn t; a token-level GAE without rewards inside the response then carries
it back to the earlier tokens:
    A_{t,n_t} = A_t,   A_{t,i} = token_gamma V_{t,i+1} - V_{t,i} + token_gamma token_lam A_{t,i+1}.
Every token's value target is A_{t,i} + V_{t,i}.

An episode cut off by the step limit is truncated, not terminated: by default it is treated as the paper
does (V(x_{T+1}) = 0, as if the episode had ended); ``bootstrap_truncated`` uses the critic's value of the
state after the last turn instead (for the bi-level estimator, it stands in for the boundary value of a
turn that was never played). The functions are pure, on plain floats, one episode at a time.
"""
from __future__ import annotations

from collections.abc import Sequence

TURN, TOKEN, BI = "turn", "token", "bi"
ESTIMATORS = (TURN, TOKEN, BI)


def final_value(truncated: bool, next_value: float, bootstrap_truncated: bool) -> float:
    """V(x_{T+1}): 0 at a terminal state, and at the step limit unless asked to bootstrap from the critic."""
    return next_value if truncated and bootstrap_truncated else 0.0


def gae(rewards: Sequence[float], values: Sequence[float], gamma: float | Sequence[float],
        lam: float | Sequence[float], last_value: float = 0.0) -> list[float]:
    """Generalised advantage estimates of one sequence of steps; ``last_value`` is V after the last step.
    ``gamma`` and ``lam`` are one number, or one per step: those of the step from k to k + 1."""
    n = len(rewards)
    if len(values) != n:
        raise ValueError(f"{n} rewards but {len(values)} values")
    gammas = [gamma] * n if isinstance(gamma, (int, float)) else list(gamma)
    lams = [lam] * n if isinstance(lam, (int, float)) else list(lam)
    if len(gammas) != n or len(lams) != n:
        raise ValueError(f"{n} steps but {len(gammas)} discounts and {len(lams)} lambdas")
    advantages = [0.0] * n
    running, next_value = 0.0, last_value
    for k in reversed(range(n)):
        delta = rewards[k] + gammas[k] * next_value - values[k]
        running = delta + gammas[k] * lams[k] * running
        advantages[k] = running
        next_value = values[k]
    return advantages


def turn_level_gae(rewards: Sequence[float], values: Sequence[float], gamma: float = 0.99, lam: float = 0.99,
                   last_value: float = 0.0) -> list[float]:
    """A_t per turn (the paper's equation); ``values`` are V(x_t), one per turn."""
    return gae(rewards, values, gamma, lam, last_value)


def _check_turns(rewards: Sequence[float], token_values: Sequence[Sequence[float]]) -> list[int]:
    lengths = [len(v) for v in token_values]
    if len(rewards) != len(lengths) or min(lengths, default=1) == 0:
        raise ValueError("every turn needs a reward and at least one response token")
    return lengths


def token_level_gae(rewards: Sequence[float], token_values: Sequence[Sequence[float]], gamma: float = 0.99,
                    lam: float = 0.99, token_gamma: float = 1.0, token_lam: float = 1.0,
                    last_value: float = 0.0) -> list[list[float]]:
    """A per response token; ``token_values[t][i]`` is the value before token i of turn t's response, and
    turn t's reward is earned by its last token."""
    lengths = _check_turns(rewards, token_values)
    flat_rewards = [r if i == n - 1 else 0.0 for r, n in zip(rewards, lengths) for i in range(n)]
    # the step after a turn's last token crosses to the next turn (or to the end)
    gammas = [gamma if i == n - 1 else token_gamma for n in lengths for i in range(n)]
    lams = [lam if i == n - 1 else token_lam for n in lengths for i in range(n)]
    flat = gae(flat_rewards, [v for turn in token_values for v in turn], gammas, lams, last_value)
    out, start = [], 0
    for n in lengths:
        out.append(flat[start:start + n])
        start += n
    return out


def bi_level_gae(rewards: Sequence[float], token_values: Sequence[Sequence[float]], gamma: float = 0.99,
                 lam: float = 0.99, token_gamma: float = 1.0, token_lam: float = 1.0,
                 last_value: float = 0.0) -> list[list[float]]:
    """VAGEN's bi-level estimate per response token (the module docstring has the equations)."""
    _check_turns(rewards, token_values)
    turn_adv = turn_level_gae(rewards, [v[-1] for v in token_values], gamma, lam, last_value)
    out = []
    for advantage, values in zip(turn_adv, token_values):
        adv = [0.0] * len(values)
        adv[-1] = running = advantage
        for i in reversed(range(len(values) - 1)):
            running = token_gamma * values[i + 1] - values[i] + token_gamma * token_lam * running
            adv[i] = running
        out.append(adv)
    return out


def turn_advantages_per_token(advantages: Sequence[float], lengths: Sequence[int]) -> list[list[float]]:
    """The turn-level A_t repeated over the |y_t| tokens of each response: one credit per turn."""
    return [[a] * n for a, n in zip(advantages, lengths, strict=True)]
