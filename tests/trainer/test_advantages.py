"""The three advantage estimators on small episodes worked out by hand (gamma = lambda = 0.5 so every
figure is exact in binary), at a terminal end and at a truncated one."""
import pytest

from trainer.advantages import (bi_level_gae, final_value, token_level_gae, turn_advantages_per_token,
                                turn_level_gae)

G = L = 0.5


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


@pytest.mark.parametrize("last, expected", [
    # flat rewards [0, 1, 2], values [1, 0.5, 0.25]
    # k=2: 1.75;  k=1: d = 1 + 0.125 - 0.5 = 0.625, A = 0.625 + 0.25*1.75 = 1.0625
    # k=0: d = 0.25 - 1 = -0.75, A = -0.75 + 0.25*1.0625 = -0.484375
    (0.0, [[-0.484375, 1.0625], [1.75]]),
    # bootstrap 2: k=2: 2.75;  k=1: 0.625 + 0.6875 = 1.3125;  k=0: -0.75 + 0.328125 = -0.421875
    (2.0, [[-0.421875, 1.3125], [2.75]]),
])
def test_token_level_gae_by_hand(last, expected):
    assert token_level_gae([1.0, 2.0], [[1.0, 0.5], [0.25]], G, L, last) == expected


@pytest.mark.parametrize("last, expected", [
    # turn values (first tokens) [1, 0.25]: t=1: A = 1.75;  t=0: d = 1 + 0.125 - 1 = 0.125, A = 0.5625
    # inside turn 0 (token gamma = lambda = 1): A_0 = 0.5 - 1 + 0.5625 = 0.0625
    (0.0, [[0.0625, 0.5625], [1.75]]),
    # bootstrap 2: t=1: 2.75;  t=0: 0.125 + 0.6875 = 0.8125;  A_0 = -0.5 + 0.8125 = 0.3125
    (2.0, [[0.3125, 0.8125], [2.75]]),
])
def test_bi_level_gae_by_hand(last, expected):
    assert bi_level_gae([1.0, 2.0], [[1.0, 0.5], [0.25]], G, L, last_value=last) == expected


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
