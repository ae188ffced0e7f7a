"""Action choice (rlcourse.policies): greedy with random ties and masks, ε-greedy for one state and a batch, softmax."""

from __future__ import annotations

import numpy as np

from rlcourse.policies import batch_epsilon_greedy, epsilon_greedy, greedy, softmax_action


def test_epsilon_greedy_zero_is_greedy_and_one_is_uniform():
    rng = np.random.default_rng(0)
    q = np.array([0.0, 3.0, -1.0])
    assert all(epsilon_greedy(q, 0.0, rng) == 1 for _ in range(100))
    counts = np.bincount([epsilon_greedy(q, 1.0, rng) for _ in range(6000)], minlength=3)
    np.testing.assert_allclose(counts / 6000, 1 / 3, atol=0.03)


def test_epsilon_greedy_rate_and_ties():
    rng = np.random.default_rng(1)
    q = np.array([0.0, 3.0, -1.0])
    n = 20_000
    picks = np.array([epsilon_greedy(q, 0.3, rng) for _ in range(n)])
    # P(greedy) = 1 - ε + ε/3 = 0.8; P(each other) = 0.1; binomial sd ≈ 0.003
    np.testing.assert_allclose(np.bincount(picks, minlength=3) / n, [0.1, 0.8, 0.1], atol=0.015)
    tied = np.array([epsilon_greedy(np.array([2.0, 2.0, 1.0]), 0.0, rng) for _ in range(4000)])
    np.testing.assert_allclose(np.bincount(tied, minlength=3) / 4000, [0.5, 0.5, 0.0], atol=0.03)
    assert isinstance(epsilon_greedy(q, 0.0, rng), int)


def test_epsilon_greedy_is_reproducible():
    q = np.zeros(3)
    a = [epsilon_greedy(q, 0.5, np.random.default_rng(7)) for _ in range(5)]
    assert len(set(a)) == 1


def test_greedy_and_epsilon_greedy_keep_to_the_mask():
    rng = np.random.default_rng(5)
    q = np.array([9.0, 1.0, 1.0, 5.0])
    mask = np.array([0, 1, 1, 0], dtype=np.int8)
    assert {greedy(q, rng, mask) for _ in range(100)} == {1, 2}  # the best available, ties at random
    picks = [epsilon_greedy(q, 1.0, rng, mask) for _ in range(2000)]
    np.testing.assert_array_equal(np.unique(picks), [1, 2])  # exploring never picks a masked action
    assert greedy(q, rng) == 0


def test_a_single_greedy_action_draws_nothing():
    """One rng.random() per ε-greedy choice without ties: the learning checks' random streams depend on it."""
    rng, twin = np.random.default_rng(6), np.random.default_rng(6)
    epsilon_greedy(np.array([0.0, 2.0, 1.0]), 0.0, rng)
    twin.random()
    assert rng.random() == twin.random()


def test_batch_epsilon_greedy():
    rng = np.random.default_rng(3)
    q = np.tile([[1.0, 1.0, 0.0]], (30_000, 1))
    a = batch_epsilon_greedy(q, 0.0, rng)
    np.testing.assert_allclose(np.bincount(a, minlength=3) / len(a), [0.5, 0.5, 0.0], atol=0.015)
    a = batch_epsilon_greedy(q, 0.3, rng)
    np.testing.assert_allclose(np.bincount(a, minlength=3) / len(a), [0.45, 0.45, 0.1], atol=0.015)


def test_softmax_follows_exp_beta_q():
    rng = np.random.default_rng(3)
    q = np.zeros(120)
    q[[7, 9]] = 1.0
    assert set(softmax_action(q, 100.0, rng) for _ in range(100)) <= {7, 9}
    picks = np.array([softmax_action(np.array([0.0, np.log(3.0)]), 1.0, rng) for _ in range(8000)])
    assert abs(picks.mean() - 0.75) < 0.02  # P(1) = 3 / (1 + 3)
