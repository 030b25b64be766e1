"""The three advantage estimators against references written from their equations (trainer/rl/advantages.py's
docstring; VAGEN's bi-level GAE, verl's token-level one): by hand on small episodes (gamma = lambda = 0.5, so
every figure is exact in binary), and on a few hundred random episodes with terminal, truncated and
bootstrapped ends. The references sum the discounted TD errors explicitly; the code runs GAE's backward
recursion, so the two share no step."""
import math
import random

import pytest

from trainer.rl.advantages import (bi_level_gae, final_value, token_level_gae, turn_advantages_per_token,
                                   turn_level_gae)

G = L = 0.5
PAIRS = [(0.99, 0.99), (1.0, 1.0), (0.99, 0.0), (0.0, 0.95), (0.9, 0.5), (0.5, 0.5), (1.0, 0.9), (0.95, 1.0)]


def discounted_sum(deltas: list[float], factors: list[float], k: int) -> float:
    """sum_{j >= k} (prod_{m=k}^{j-1} factors[m]) deltas[j]"""
    return sum(math.prod(factors[k:j]) * deltas[j] for j in range(k, len(deltas)))


def reference_turn(rewards, values, gamma, lam, last):
    following = list(values[1:]) + [last]
    deltas = [r + gamma * v1 - v for r, v, v1 in zip(rewards, values, following)]
    return [discounted_sum(deltas, [gamma * lam] * len(deltas), t) for t in range(len(deltas))]


def reference_token(rewards, token_values, gamma, lam, token_gamma, token_lam, last):
    steps = [(t, i) for t, values in enumerate(token_values) for i in range(len(values))]
    values = [token_values[t][i] for t, i in steps]
    ends = [i == len(token_values[t]) - 1 for t, i in steps]   # a turn's last token: the step leaves the turn
    gammas = [gamma if end else token_gamma for end in ends]
    factors = [g * (lam if end else token_lam) for g, end in zip(gammas, ends)]
    following = values[1:] + [last]
    deltas = [(rewards[t] if end else 0.0) + g * v1 - v
              for (t, _), end, g, v, v1 in zip(steps, ends, gammas, values, following)]
    flat = [discounted_sum(deltas, factors, k) for k in range(len(steps))]
    return [[flat[steps.index((t, i))] for i in range(len(v))] for t, v in enumerate(token_values)]


def reference_bi(rewards, token_values, gamma, lam, token_gamma, token_lam, last):
    turn = reference_turn(rewards, [v[-1] for v in token_values], gamma, lam, last)
    out = []
    for advantage, values in zip(turn, token_values):
        n = len(values)
        deltas = [token_gamma * values[i + 1] - values[i] for i in range(n - 1)]
        out.append([discounted_sum(deltas, [token_gamma * token_lam] * (n - 1), i)
                    + (token_gamma * token_lam) ** (n - 1 - i) * advantage for i in range(n)])
    return out


def random_episode(rng: random.Random):
    turns = rng.randint(1, 30)
    rewards = [rng.choice([0.0, rng.uniform(-1, 1), 1.0, -0.5]) for _ in range(turns)]
    token_values = [[rng.uniform(-3, 3) for _ in range(rng.randint(1, 8))] for _ in range(turns)]
    end = rng.choice(["terminal", "truncated", "bootstrapped"])
    last = final_value(end != "terminal", rng.uniform(-3, 3), bootstrap_truncated=end == "bootstrapped")
    return rewards, token_values, last


@pytest.mark.parametrize("gamma, lam", PAIRS)
def test_every_estimator_equals_its_reference_on_random_episodes(gamma, lam):
    rng = random.Random(f"{gamma}/{lam}")
    worst = {"turn": 0.0, "token": 0.0, "bi": 0.0}
    for _ in range(300):
        rewards, token_values, last = random_episode(rng)
        token_gamma, token_lam = rng.choice([(1.0, 1.0), (gamma, lam), (0.9, 0.7)])
        states = [v[0] for v in token_values]
        pairs = [("turn", turn_level_gae(rewards, states, gamma, lam, last),
                  reference_turn(rewards, states, gamma, lam, last)),
                 ("token", token_level_gae(rewards, token_values, gamma, lam, token_gamma, token_lam, last),
                  reference_token(rewards, token_values, gamma, lam, token_gamma, token_lam, last)),
                 ("bi", bi_level_gae(rewards, token_values, gamma, lam, token_gamma, token_lam, last),
                  reference_bi(rewards, token_values, gamma, lam, token_gamma, token_lam, last))]
        for name, got, want in pairs:
            flat_got = [a for x in got for a in (x if isinstance(x, list) else [x])]
            flat_want = [a for x in want for a in (x if isinstance(x, list) else [x])]
            assert len(flat_got) == len(flat_want)
            worst[name] = max([worst[name]] + [abs(a - b) for a, b in zip(flat_got, flat_want)])
    assert max(worst.values()) < 1e-9, worst
    print(f"[advantages] gamma {gamma}, lambda {lam}: max |code - reference| over 300 episodes {worst}")


@pytest.mark.parametrize("bootstrap, expected", [
    # terminal (or truncated, the paper's way: V(x_3) = 0)
    # t=2: d = 2 - 0.25 = 1.75;  t=1: d = 0 + 0.5*0.25 - 1 = -0.875, A = -0.875 + 0.25*1.75 = -0.4375
    # t=0: d = 1 + 0.5*1 - 0.5 = 1, A = 1 + 0.25*(-0.4375) = 0.890625
    (False, [0.890625, -0.4375, 1.75]),
    # truncated, bootstrapped from V(x_3) = 2: t=2: d = 2 + 1 - 0.25 = 2.75
    # t=1: A = -0.875 + 0.25*2.75 = -0.1875;  t=0: A = 1 + 0.25*(-0.1875) = 0.953125
    (True, [0.953125, -0.1875, 2.75]),
])
def test_turn_level_gae_by_hand(bootstrap, expected):
    last = final_value(truncated=True, next_value=2.0, bootstrap_truncated=bootstrap)
    assert turn_level_gae([1.0, 0.0, 2.0], [0.5, 1.0, 0.25], G, L, last) == expected


def test_a_terminal_state_never_bootstraps():
    assert final_value(truncated=False, next_value=2.0, bootstrap_truncated=True) == 0.0


@pytest.mark.parametrize("token_discount, last, expected", [
    # flat rewards [0, 1, 2], values [1, 0.5, 0.25]; from a turn's last token on, gamma = lambda = 0.5
    # k=2: 1.75;  k=1: d = 1 + 0.125 - 0.5 = 0.625, A = 0.625 + 0.25*1.75 = 1.0625
    # inside turn 0 (token gamma = lambda = 1): k=0: d = 0.5 - 1 = -0.5, A = -0.5 + 1.0625 = 0.5625
    (1.0, 0.0, [[0.5625, 1.0625], [1.75]]),
    # bootstrap 2: k=2: 2.75;  k=1: 0.625 + 0.6875 = 1.3125;  k=0: -0.5 + 1.3125 = 0.8125
    (1.0, 2.0, [[0.8125, 1.3125], [2.75]]),
    # inside turn 0 at 0.5 too: k=0: d = 0.25 - 1 = -0.75, A = -0.75 + 0.25*1.0625 = -0.484375
    (0.5, 0.0, [[-0.484375, 1.0625], [1.75]]),
])
def test_token_level_gae_by_hand(token_discount, last, expected):
    assert token_level_gae([1.0, 2.0], [[1.0, 0.5], [0.25]], G, L, token_discount, token_discount, last) == expected


@pytest.mark.parametrize("last, expected", [
    # boundary values (last tokens) [0.5, 0.75]: t=1: A = 2 - 0.75 = 1.25
    # t=0: d = 1 + 0.5*0.75 - 0.5 = 0.875, A = 0.875 + 0.25*1.25 = 1.1875
    # inside (token gamma = lambda = 1): turn 1: 0.75 - 0.25 + 1.25 = 1.75;  turn 0: 0.5 - 1 + 1.1875 = 0.6875
    (0.0, [[0.6875, 1.1875], [1.75, 1.25]]),
    # bootstrap 2: t=1: 2 + 1 - 0.75 = 2.25;  t=0: 0.875 + 0.5625 = 1.4375;  inside: 2.75 and 0.9375
    (2.0, [[0.9375, 1.4375], [2.75, 2.25]]),
])
def test_bi_level_gae_by_hand(last, expected):
    assert bi_level_gae([1.0, 2.0], [[1.0, 0.5], [0.25, 0.75]], G, L, last_value=last) == expected


def test_turn_level_advantage_is_identical_across_a_turns_tokens():
    advantages = turn_level_gae([1.0, 0.0, 2.0], [0.5, 1.0, 0.25], G, L)
    per_token = turn_advantages_per_token(advantages, [3, 1, 2])
    assert [len(t) for t in per_token] == [3, 1, 2]
    assert all(set(t) == {a} for t, a in zip(per_token, advantages))


def test_mismatched_inputs_are_refused():
    with pytest.raises(ValueError):
        turn_level_gae([1.0], [0.5, 0.5])
    with pytest.raises(ValueError):
        token_level_gae([1.0], [[]])
    with pytest.raises(ValueError):
        bi_level_gae([1.0, 0.0], [[0.5]])
