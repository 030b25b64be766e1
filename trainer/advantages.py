"""Advantage estimators for multi-turn agent PPO: ERA's turn-level GAE and the two it is compared with.

Turn-level (the paper's, section "Turn-level Policy Optimization"): a whole response is one action, the
critic gives one value V(x_t) per turn from the state input alone, and
    delta_t = r_t + gamma V(x_{t+1}) - V(x_t),   A_t = sum_l (gamma lambda)^l delta_{t+l},
with the terminal bootstrap V(x_{T+1}) = 0. A_t is shared by every token of the response.

Token-level (RLHF-style): every response token is a step with its own value, the turn's reward sits on
its last token, and GAE runs over the tokens of all turns in order.

Bi-level (VAGEN's): the turn-level GAE above, computed from each turn's first-token value, gives the
advantage of a turn's last token; a token-level GAE inside the response (no reward before the end)
carries it back to the earlier tokens.

An episode cut off by the step limit is truncated, not terminated: by default it is treated as the paper
does (V(x_{T+1}) = 0, as if the episode had ended); ``bootstrap_truncated`` uses the critic's value of the
state after the last turn instead. The functions are pure, on plain floats, one episode at a time.
"""
from __future__ import annotations

from collections.abc import Sequence

TURN, TOKEN, BI = "turn", "token", "bi"
ESTIMATORS = (TURN, TOKEN, BI)


def final_value(truncated: bool, next_value: float, bootstrap_truncated: bool) -> float:
    """V(x_{T+1}): 0 at a terminal state, and at the step limit unless asked to bootstrap from the critic."""
    return next_value if truncated and bootstrap_truncated else 0.0


def gae(rewards: Sequence[float], values: Sequence[float], gamma: float, lam: float,
        last_value: float = 0.0) -> list[float]:
    """Generalised advantage estimates of one sequence of steps; ``last_value`` is V after the last step."""
    if len(rewards) != len(values):
        raise ValueError(f"{len(rewards)} rewards but {len(values)} values")
    advantages = [0.0] * len(rewards)
    running, next_value = 0.0, last_value
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * next_value - values[t]
        running = delta + gamma * lam * running
        advantages[t] = running
        next_value = values[t]
    return advantages


def turn_level_gae(rewards: Sequence[float], values: Sequence[float], gamma: float = 0.99, lam: float = 0.99,
                   last_value: float = 0.0) -> list[float]:
    """A_t per turn (the paper's equation); ``values`` are V(x_t), one per turn."""
    return gae(rewards, values, gamma, lam, last_value)


def token_level_gae(rewards: Sequence[float], token_values: Sequence[Sequence[float]], gamma: float = 0.99,
                    lam: float = 0.99, last_value: float = 0.0) -> list[list[float]]:
    """A per response token; ``token_values[t][i]`` is the value before token i of turn t's response, and
    turn t's reward is earned by its last token."""
    lengths = [len(v) for v in token_values]
    if len(rewards) != len(lengths) or min(lengths, default=1) == 0:
        raise ValueError("every turn needs a reward and at least one response token")
    flat_rewards = [r if i == n - 1 else 0.0 for r, n in zip(rewards, lengths) for i in range(n)]
    flat = gae(flat_rewards, [v for turn in token_values for v in turn], gamma, lam, last_value)
    out, start = [], 0
    for n in lengths:
        out.append(flat[start:start + n])
        start += n
    return out


def bi_level_gae(rewards: Sequence[float], token_values: Sequence[Sequence[float]], gamma: float = 0.99,
                 lam: float = 0.99, token_gamma: float = 1.0, token_lam: float = 1.0,
                 last_value: float = 0.0) -> list[list[float]]:
    """Turn-level GAE over the turns' first-token values seeds the last token of each response; a
    token-level GAE without rewards carries it back through the response."""
    turn_adv = turn_level_gae(rewards, [v[0] for v in token_values], gamma, lam, last_value)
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
