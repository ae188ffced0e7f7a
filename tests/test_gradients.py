"""Semi-gradient and full gradient of the TD loss: finite differences, torch autograd, expected updates."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rlcourse.input_space.linear import sarsa_update
from rlcourse.semi_gradient.gradients import (
    LinearMRP,
    autograd_gradient,
    expected_gradient,
    expected_trajectory,
    fixed_point,
    full_gradient,
    full_gradient_loss,
    full_gradient_v,
    semi_gradient,
    semi_gradient_loss,
    semi_gradient_v,
    td_error,
    td_error_v,
)

N_ACTIONS, J, GAMMA = 3, 5, 0.9


def _transitions(seed: int, n: int = 20):
    """Random linear-Q transitions, half of them with a = a', some terminal."""
    rng = np.random.default_rng(seed)
    for k in range(n):
        w = rng.standard_normal((N_ACTIONS, J))
        a = int(rng.integers(N_ACTIONS))
        a_next = a if k % 2 == 0 else int((a + 1 + rng.integers(N_ACTIONS - 1)) % N_ACTIONS)
        yield w, rng.random(J), a, float(rng.standard_normal()), rng.random(J), a_next, bool(k % 5 == 4)


def _loss(w, phi, a, r, phi_next, a_next, terminated, gamma, target_w=None):
    """E(w) = ½ [r + γ Q(s',a'|target_w) − Q(s,a|w)]²; target_w = w is the full loss, a copy the frozen one."""
    target_w = w if target_w is None else target_w
    target = r if terminated else r + gamma * target_w[a_next] @ phi_next
    return 0.5 * (target - w[a] @ phi) ** 2


def _numerical_gradient(f, w, eps=1e-6):
    grad = np.zeros_like(w)
    for idx in np.ndindex(w.shape):
        step = np.zeros_like(w)
        step[idx] = eps
        grad[idx] = (f(w + step) - f(w - step)) / (2 * eps)
    return grad


def test_td_error_known_value():
    w = np.array([[1.0, 2.0], [0.5, -1.0]])
    phi, phi_next = np.array([1.0, 0.5]), np.array([0.0, 2.0])
    # Q(s,0) = 2, Q(s',1) = -2: δ = 1 + 0.9·(−2) − 2 = −2.8
    assert td_error(w, phi, 0, 1.0, phi_next, 1, False, 0.9) == pytest.approx(-2.8)
    # terminal: δ = r − Q(s,a), phi_next / action_next unused
    assert td_error(w, phi, 0, 1.0, None, None, True, 0.9) == pytest.approx(-1.0)


def test_semi_gradient_is_minus_delta_phi_in_row_a():
    for w, phi, a, r, phi_n, a_n, done in _transitions(0):
        grad = semi_gradient(w, phi, a, r, phi_n, a_n, done, GAMMA)
        delta = td_error(w, phi, a, r, phi_n, a_n, done, GAMMA)
        expected = np.zeros_like(w)
        expected[a] = -delta * phi
        np.testing.assert_allclose(grad, expected, atol=1e-12)


def test_semi_gradient_equals_derivative_with_frozen_target():
    for w, phi, a, r, phi_n, a_n, done in _transitions(1):
        frozen = w.copy()
        numerical = _numerical_gradient(lambda v: _loss(v, phi, a, r, phi_n, a_n, done, GAMMA, frozen), w)
        np.testing.assert_allclose(semi_gradient(w, phi, a, r, phi_n, a_n, done, GAMMA), numerical, atol=1e-7)


def test_full_gradient_equals_derivative_of_the_loss():
    for w, phi, a, r, phi_n, a_n, done in _transitions(2):
        numerical = _numerical_gradient(lambda v: _loss(v, phi, a, r, phi_n, a_n, done, GAMMA), w)
        np.testing.assert_allclose(full_gradient(w, phi, a, r, phi_n, a_n, done, GAMMA), numerical, atol=1e-7)


def test_full_gradient_rows_add_when_a_equals_a_next():
    w = np.array([[1.0, 2.0], [0.5, -1.0]])
    phi, phi_next = np.array([1.0, 0.5]), np.array([0.0, 2.0])
    delta = td_error(w, phi, 1, 1.0, phi_next, 1, False, 0.9)  # 1 + 0.9·(−2) − 0 = −0.8
    assert delta == pytest.approx(-0.8)
    grad = full_gradient(w, phi, 1, 1.0, phi_next, 1, False, 0.9)
    np.testing.assert_allclose(grad[1], delta * (0.9 * phi_next - phi))
    np.testing.assert_allclose(grad[0], 0.0)


def test_full_equals_semi_at_terminal_steps():
    for w, phi, a, r, phi_n, a_n, _ in _transitions(3):
        np.testing.assert_array_equal(
            full_gradient(w, phi, a, r, phi_n, a_n, True, GAMMA), semi_gradient(w, phi, a, r, phi_n, a_n, True, GAMMA)
        )


def test_semi_gradient_descent_is_sarsa():
    alpha = 0.1
    for w, phi, a, r, phi_n, a_n, done in _transitions(4):
        step = w - alpha * semi_gradient(w, phi, a, r, phi_n, a_n, done, GAMMA)
        np.testing.assert_allclose(step, sarsa_update(w, phi, a, r, phi_n, a_n, done, alpha, GAMMA), atol=1e-12)


def test_stop_gradient_in_torch_gives_the_semi_gradient_and_no_detach_the_full():
    for w, phi, a, r, phi_n, a_n, done in _transitions(5):
        args = (w, phi, a, r, phi_n, a_n, done, GAMMA)
        np.testing.assert_allclose(autograd_gradient(semi_gradient_loss, *args), semi_gradient(*args), atol=1e-12)
        np.testing.assert_allclose(autograd_gradient(full_gradient_loss, *args), full_gradient(*args), atol=1e-12)


def test_torch_losses_value_and_batch_mean():
    q_sa = torch.tensor([1.0, 2.0], requires_grad=True)
    q_next = torch.tensor([3.0, 5.0], requires_grad=True)
    reward, done = torch.tensor([0.5, 1.0]), torch.tensor([False, True])
    # δ = (0.5 + 0.9·3 − 1, 1 − 2) = (2.2, −1):  mean ½δ² = (2.42 + 0.5)/2
    for loss_fn in (semi_gradient_loss, full_gradient_loss):
        loss = loss_fn(q_sa, q_next, reward, 0.9, done)
        assert loss.item() == pytest.approx((0.5 * 2.2**2 + 0.5) / 2)
    semi_gradient_loss(q_sa, q_next, reward, 0.9, done).backward()
    assert q_next.grad is None or torch.all(q_next.grad == 0)  # the target is a constant


def test_v_gradients_match_finite_differences_and_broadcast():
    rng = np.random.default_rng(6)
    w, x, x_next = rng.standard_normal(4), rng.random((6, 4)), rng.random((6, 4))
    reward, done = rng.standard_normal(6), np.array([False, True, False, False, True, False])
    batch_semi = semi_gradient_v(w, x, reward, x_next, done, GAMMA)
    batch_full = full_gradient_v(w, x, reward, x_next, done, GAMMA)
    assert batch_semi.shape == batch_full.shape == (6, 4)
    for k in range(6):

        def loss(v, frozen=None):
            target_w = v if frozen is None else frozen
            target = reward[k] + (0.0 if done[k] else GAMMA * target_w @ x_next[k])
            return 0.5 * (target - v @ x[k]) ** 2

        np.testing.assert_allclose(batch_full[k], _numerical_gradient(loss, w), atol=1e-7)
        np.testing.assert_allclose(batch_semi[k], _numerical_gradient(lambda v: loss(v, w.copy()), w), atol=1e-7)
        assert float(td_error_v(w, x[k], reward[k], x_next[k], done[k], GAMMA)) == pytest.approx(
            reward[k] + (0 if done[k] else GAMMA * w @ x_next[k]) - w @ x[k]
        )


def _random_mrp(seed: int) -> LinearMRP:
    rng = np.random.default_rng(seed)
    p = rng.random((5, 5))
    return LinearMRP(
        features=rng.standard_normal((5, 3)),
        transitions=p / p.sum(1, keepdims=True),
        rewards=rng.standard_normal((5, 5)),
        weighting=rng.random(5),
        gamma=0.8,
    )


def test_expected_gradients_are_averages_and_gradients_of_their_objectives():
    mrp = _random_mrp(7)
    w = np.random.default_rng(8).standard_normal(3)
    x, p, d = mrp.features, mrp.transitions, mrp.weighting
    s, s2 = np.meshgrid(np.arange(5), np.arange(5), indexing="ij")
    weight = (d[:, None] * p)[..., None]
    sampled = {
        name: (weight * fn(w, x[s], mrp.rewards, x[s2], False, mrp.gamma)).sum(axis=(0, 1))
        for name, fn in (("semi", semi_gradient_v), ("full", full_gradient_v))
    }
    np.testing.assert_allclose(expected_gradient(mrp, w, "semi"), sampled["semi"], atol=1e-12)
    np.testing.assert_allclose(expected_gradient(mrp, w, "full"), sampled["full"], atol=1e-12)

    def mean_sq_td(v):
        return 0.5 * np.sum(d[:, None] * p * mrp.td_errors(v) ** 2)

    def bellman_error(v):
        return 0.5 * np.sum(d * (p * mrp.td_errors(v)).sum(1) ** 2)

    np.testing.assert_allclose(expected_gradient(mrp, w, "full"), _numerical_gradient(mean_sq_td, w), atol=1e-6)
    np.testing.assert_allclose(expected_gradient(mrp, w, "bellman"), _numerical_gradient(bellman_error, w), atol=1e-6)
    with pytest.raises(ValueError):
        expected_gradient(mrp, w, "half")


@pytest.mark.parametrize("kind", ["semi", "full", "bellman"])
def test_fixed_point_zeroes_the_expected_gradient_and_descent_reaches_it(kind):
    mrp = _random_mrp(9)
    w_star = fixed_point(mrp, kind)
    np.testing.assert_allclose(expected_gradient(mrp, w_star, kind), 0.0, atol=1e-10)
    if kind != "semi":  # descent on a convex objective: converges for a small step
        w = expected_trajectory(mrp, np.zeros(3), alpha=0.05, sweeps=20000, kind=kind)[-1]
        np.testing.assert_allclose(w, w_star, atol=1e-6)


def test_true_values_solve_the_bellman_equation():
    mrp = _random_mrp(10)
    v = mrp.true_values()
    r_bar = (mrp.transitions * mrp.rewards).sum(1)
    np.testing.assert_allclose(v, r_bar + mrp.gamma * mrp.transitions @ v, atol=1e-12)
