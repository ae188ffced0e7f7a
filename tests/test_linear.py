"""Linear Q-values, the SARSA(0) step and the batch SARSA(λ) agent."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.input_space.linear import SarsaLambda, q_values, sarsa_update


def test_q_values_known_and_shapes():
    w = np.array([[1.0, 2.0, 3.0], [0.0, -1.0, 0.5]])
    phi = np.array([1.0, 0.5, 2.0])
    np.testing.assert_allclose(q_values(w, phi), [1 + 1 + 6, -0.5 + 1.0])
    batch = np.stack([phi, 2 * phi, np.zeros(3)])
    q = q_values(w, batch)
    assert q.shape == (3, 2)
    np.testing.assert_allclose(q, [[8.0, 0.5], [16.0, 1.0], [0.0, 0.0]])


def test_sarsa_update_known_value_and_no_mutation():
    w = np.array([[0.5, -1.0], [2.0, 0.0], [0.0, 1.0]])
    w0 = w.copy()
    phi, phi_next = np.array([1.0, 0.5]), np.array([0.0, 2.0])
    new = sarsa_update(w, phi, 0, -1.0, phi_next, 2, False, alpha=0.1, gamma=0.9)
    # Q(s,a)=0.5-0.5=0, Q(s',a')=2 -> δ = -1 + 1.8 - 0 = 0.8 ; Δw_0 = 0.08 φ
    np.testing.assert_allclose(new, [[0.58, -0.96], [2.0, 0.0], [0.0, 1.0]])
    np.testing.assert_array_equal(w, w0)
    assert new is not w


def test_sarsa_update_terminal_target_is_reward_alone():
    w = np.array([[0.5, -1.0], [2.0, 0.0], [0.0, 1.0]])
    phi = np.array([1.0, 0.5])
    new = sarsa_update(w, phi, 1, -1.0, np.full(2, np.nan), 0, True, alpha=0.5, gamma=1.0)
    # Q(s,1)=2 -> δ = -1 - 2 = -3 ; Δw_1 = -1.5 φ  (phi_next unused: NaN must not leak)
    np.testing.assert_allclose(new, [[0.5, -1.0], [0.5, -0.75], [0.0, 1.0]])


def test_sarsa_uses_the_next_action_not_the_max():
    w = np.array([[0.0, 0.0], [10.0, 10.0]])
    phi = np.array([1.0, 0.0])
    new = sarsa_update(w, phi, 0, 0.0, phi, 0, False, alpha=1.0, gamma=1.0)
    np.testing.assert_allclose(new, w)  # δ = 0 + Q(s',0) − Q(s,0) = 0; Q-learning would use 10


@pytest.mark.parametrize("trace", ["accumulating", "replacing"])
def test_sarsa_lambda_zero_is_sarsa_update_per_run(trace):
    rng = np.random.default_rng(4)
    R, A, J = 5, 3, 4
    agent = SarsaLambda(R, A, J, alpha=0.3, gamma=0.95, lam=0.0, trace=trace)
    agent.weights = rng.normal(size=(R, A, J))
    for _ in range(4):
        phi, phi_next = rng.random((R, J)), rng.random((R, J))
        a, a_next = rng.integers(A, size=R), rng.integers(A, size=R)
        reward, term = rng.normal(size=R), rng.random(R) < 0.3
        expected = np.stack(
            [
                sarsa_update(agent.weights[r], phi[r], a[r], reward[r], phi_next[r], a_next[r], term[r], 0.3, 0.95)
                for r in range(R)
            ]
        )
        agent.update(phi, a, reward, phi_next, a_next, term)
        np.testing.assert_allclose(agent.weights, expected, rtol=1e-12)


@pytest.mark.parametrize("trace", ["accumulating", "replacing"])
@pytest.mark.parametrize("lam, n_steps", [(0.8, 30), (0.05, 200)])  # 0.045^200: the trace scale is renormalised
def test_sarsa_lambda_matches_a_hand_written_single_run(trace, lam, n_steps):
    rng = np.random.default_rng(5)
    R, A, J, alpha, gamma = 3, 3, 6, 0.2, 0.9
    agent = SarsaLambda(R, A, J, alpha=alpha, gamma=gamma, lam=lam, trace=trace)
    w, z = np.zeros((R, A, J)), np.zeros((R, A, J))
    for _ in range(n_steps):
        phi, phi_next = rng.random((R, J)), rng.random((R, J))
        a, a_next = rng.integers(A, size=R), rng.integers(A, size=R)
        reward, term = -np.ones(R), rng.random(R) < (0.1 if n_steps < 100 else 0.002)
        active = rng.random(R) < 0.9
        for r in range(R):
            delta = reward[r] + (0 if term[r] else gamma * w[r, a_next[r]] @ phi_next[r]) - w[r, a[r]] @ phi[r]
            z[r] *= gamma * lam
            z[r, a[r]] = z[r, a[r]] + phi[r] if trace == "accumulating" else np.maximum(z[r, a[r]], phi[r])
            if active[r]:
                w[r] += alpha * delta * z[r]
            if term[r]:
                z[r] = 0
        agent.update(phi, a, reward, phi_next, a_next, term, active=active)
        np.testing.assert_allclose(agent.weights, w, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(agent.traces, z, rtol=1e-12, atol=1e-14)


def test_sarsa_lambda_tabular_chain_learns_exact_values():
    """Deterministic chain 0 → 1 → 2 → goal, reward −1: with one-hot features Q converges to −3, −2, −1."""
    agent = SarsaLambda(2, 1, 3, alpha=0.5, gamma=1.0, lam=0.7, trace="replacing")
    eye = np.eye(3)
    for _ in range(200):
        for s in range(3):
            term = np.full(2, s == 2)
            nxt = eye[min(s + 1, 2)]
            agent.update(
                np.tile(eye[s], (2, 1)), np.zeros(2, int), -np.ones(2), np.tile(nxt, (2, 1)), np.zeros(2, int), term
            )
    np.testing.assert_allclose(agent.weights[:, 0], [[-3, -2, -1]] * 2, atol=1e-6)
