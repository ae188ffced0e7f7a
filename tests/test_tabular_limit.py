"""The tabular limit: sharp RBFs turn the semi-gradient into SARSA; the full gradient stays α γ |δ| away."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.semi_gradient.gradients import semi_gradient
from rlcourse.semi_gradient.tabular_limit import (
    Transitions,
    chain_features,
    random_transitions,
    tabular_limit_gaps,
    tabular_sarsa_update,
    update_gaps,
)


@pytest.fixture(scope="module")
def result():
    return tabular_limit_gaps(seed=0)


def test_chain_features_overlap_and_sharp_limit():
    phi = chain_features(4, 1.0)
    assert phi[0, 0] == 1.0 and phi[0, 1] == pytest.approx(np.exp(-0.5)) and phi[0, 2] == pytest.approx(np.exp(-2))
    np.testing.assert_allclose(chain_features(6, 0.05), np.eye(6), atol=1e-80)


def test_tabular_sarsa_update_known_values():
    q = np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]])
    new = tabular_sarsa_update(q, 1, 0, 1.0, 2, 1, False, 0.5, 0.9)  # δ = 1 + 0.9·5 − 1 = 4.5
    assert new[0, 1] == pytest.approx(1.0 + 0.5 * 4.5)
    assert np.count_nonzero(new != q) == 1 and q[0, 1] == 1.0  # one entry, input untouched
    assert tabular_sarsa_update(q, 1, 0, 1.0, 2, 1, True, 0.5, 0.9)[0, 1] == pytest.approx(1.0)  # δ = 0


def test_semi_gradient_reaches_sarsa_at_the_smallest_width(result):
    assert result.widths[-1] < result.widths[0]
    assert result.semi[-1] <= 1e-9
    assert result.semi_row[-1] <= 1e-9
    assert result.semi[0] > 1.0  # overlapping features: far from tabular
    assert np.all(np.diff(result.semi) <= 1e-12)  # the gap shrinks monotonically with σ


def test_full_gradient_gap_stays_alpha_gamma_delta(result):
    assert result.full_limit > 0.5
    assert result.full[-1] == pytest.approx(result.full_limit, abs=1e-9)
    assert result.full_row_same[-1] > 0.5  # visible in row a exactly when a = a'
    assert result.full_row_other[-1] <= 1e-9  # a ≠ a': row a is SARSA's, row a' is not


def test_single_transition_in_the_limit_is_exact():
    """σ → 0, a = a', s = s': SARSA moves Q(s,a) by αδ, the full gradient by αδ(1 − γ)."""
    weights = np.array([[0.2, -0.4, 1.0], [0.0, 0.3, -0.1]])
    phi = chain_features(3, 0.05)
    alpha, gamma, reward = 0.5, 0.9, 1.0
    delta = reward + gamma * weights[1, 2] - weights[1, 2]
    t = Transitions(*(np.array([v]) for v in (2, 1, reward, 2, 1, False)))
    gaps = update_gaps(weights, phi, t, alpha, gamma)
    assert gaps["semi"][0] == pytest.approx(0.0, abs=1e-15)
    assert gaps["full"][0] == pytest.approx(alpha * gamma * abs(delta), rel=1e-12)
    step = weights - alpha * semi_gradient(weights, phi[2], 1, reward, phi[2], 1, False, gamma)
    assert step[1, 2] - weights[1, 2] == pytest.approx(alpha * delta)


def test_terminal_transitions_give_no_gap_for_either():
    rng = np.random.default_rng(1)
    t = random_transitions(50, 8, 2, rng, p_terminal=1.0)
    gaps = update_gaps(rng.standard_normal((2, 8)), chain_features(8, 0.05), t, 0.5, 0.9)
    assert gaps["semi"].max() <= 1e-12 and gaps["full"].max() <= 1e-12


def test_deterministic_for_a_seed():
    a, b = tabular_limit_gaps(n_transitions=20, seed=3), tabular_limit_gaps(n_transitions=20, seed=3)
    np.testing.assert_array_equal(a.full, b.full)


def test_pluggable_gradients_detect_a_semi_gradient_that_keeps_the_target():
    """Passing the full gradient as 'semi' (the mistake 'target included') leaves a finite gap."""
    from rlcourse.semi_gradient.gradients import full_gradient

    wrong = tabular_limit_gaps(n_transitions=40, seed=2, semi_gradient_fn=full_gradient)
    assert wrong.semi[-1] > 0.1
