"""A-split / A-presplit (S&B Ex. 11.2, §11.6) and Baird's counterexample (S&B §11.2, Fig. 11.2)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.semi_gradient.asplit import APresplitEnv, ASplitEnv, fixed_points, run_td, tail_average
from rlcourse.semi_gradient.baird import (
    ALPHA,
    BEHAVIOUR,
    GAMMA,
    TARGET,
    UNIFORM,
    W0,
    BairdEnv,
    baird_features,
    run_dp,
    run_off_policy_td,
)
from rlcourse.semi_gradient.finite_mdp import linear_mrp
from rlcourse.semi_gradient.gradients import expected_gradient, expected_trajectory, semi_gradient_v

ENVS = [
    ("rlcourse/ASplit-v0", {}),
    ("rlcourse/APresplit-v0", {}),
    ("rlcourse/APresplit-v0", {"aliased": False}),
    ("rlcourse/Baird-v0", {}),
]


@pytest.mark.parametrize("env_id, kwargs", ENVS)
def test_check_env(env_id, kwargs):
    check_env(gym.make(env_id, **kwargs).unwrapped, skip_render_check=True)


def _empirical_next(env: gym.Env, state_obs: int, action: int, n: int, seed: int) -> np.ndarray:
    """Distribution of the next observation from the first observation equal to ``state_obs``."""
    counts = np.zeros(env.observation_space.n)
    env.reset(seed=seed)
    for _ in range(n):
        obs, _ = env.reset()
        while obs != state_obs:
            obs, *_ = env.step(0)
        counts[env.step(action)[0]] += 1
    return counts / n


def test_asplit_dynamics():
    env = gym.make("rlcourse/ASplit-v0")
    obs, info = env.reset(seed=0)
    assert obs == 0 and info["state"] == "A"
    np.testing.assert_allclose(_empirical_next(env, 0, 0, 2000, seed=1), [0, 0.5, 0.5, 0], atol=0.03)
    returns = []
    for _ in range(200):
        env.reset()
        b_or_c, r1, done1, *_ = env.step(0)
        terminal, r2, done2, *_ = env.step(0)
        assert (r1, done1, done2, terminal) == (0.0, False, True, 3)
        assert r2 == (1.0 if b_or_c == 1 else 0.0)
        returns.append(r2)
    assert 0.4 < np.mean(returns) < 0.6


def test_apresplit_aliased_looks_like_asplit_but_is_presplit():
    env = gym.make("rlcourse/APresplit-v0")
    seen = set()
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        assert obs == 0 and info["state"] in ("A1", "A2")
        nxt, *_ = env.step(0)
        assert nxt == (1 if info["state"] == "A1" else 2)  # deterministic given the hidden state
        seen.add(info["state"])
    assert seen == {"A1", "A2"}


def test_visit_weighting_and_true_values():
    mrp = linear_mrp(ASplitEnv(), gamma=1.0)
    np.testing.assert_allclose(mrp.weighting, [1.0, 0.5, 0.5, 0.0])
    np.testing.assert_allclose(mrp.true_values(), [0.5, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(linear_mrp(APresplitEnv(), 1.0).true_values(), [1.0, 0.0, 1.0, 0.0, 0.0])


def test_asplit_exact_fixed_points_are_sutton_bartos():
    fp = fixed_points(ASplitEnv())
    np.testing.assert_allclose(fp["semi"], [0.5, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(fp["full"], [0.5, 0.75, 0.25], atol=1e-12)  # naive residual gradient
    np.testing.assert_allclose(fp["bellman"], [0.5, 1.0, 0.0], atol=1e-12)  # double sampling fixes it


def test_apresplit_fixed_points():
    aliased, tabular = fixed_points(APresplitEnv(aliased=True)), fixed_points(APresplitEnv(aliased=False))
    np.testing.assert_allclose(aliased["semi"], [0.5, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(aliased["full"], [0.5, 0.75, 0.25], atol=1e-12)
    np.testing.assert_allclose(aliased["bellman"], [0.5, 0.75, 0.25], atol=1e-12)  # S&B §11.6
    for kind in ("semi", "full", "bellman"):  # deterministic
        np.testing.assert_allclose(tabular[kind], [1.0, 0.0, 1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("kind, expected", [("semi", [0.5, 1.0, 0.0]), ("full", [0.5, 0.75, 0.25])])
def test_asplit_expected_updates_converge(kind, expected):
    w = expected_trajectory(linear_mrp(ASplitEnv(), 1.0), np.zeros(3), alpha=0.1, sweeps=2000, kind=kind)
    np.testing.assert_allclose(w[-1], expected, atol=1e-8)


@pytest.mark.parametrize("kind, expected", [("semi", [1.0, 0.0]), ("full", [0.75, 0.25])])
def test_asplit_sampled_td_reaches_the_fixed_points(kind, expected):
    traj = run_td(gym.make("rlcourse/ASplit-v0"), kind, episodes=5000, alpha=0.02, seed=0)
    assert traj.shape == (5001, 3)
    np.testing.assert_allclose(tail_average(traj)[1:], expected, atol=0.02)  # B, C
    np.testing.assert_array_equal(traj, run_td(gym.make("rlcourse/ASplit-v0"), kind, 5000, 0.02, seed=0))


@pytest.mark.parametrize("kind", ["semi", "full"])
def test_deterministic_apresplit_both_reach_true_values(kind):
    traj = run_td(gym.make("rlcourse/APresplit-v0", aliased=False), kind, episodes=2000, alpha=0.05, seed=0)
    np.testing.assert_allclose(traj[-1], [1.0, 0.0, 1.0, 0.0], atol=1e-3)


# ---------------------------------------------------------------------------------------------------- Baird
def test_baird_features_and_dynamics():
    x = baird_features()
    np.testing.assert_allclose(x @ np.arange(1.0, 9.0), [2 * i + 8 for i in range(1, 7)] + [7 + 16])
    env = BairdEnv()
    np.testing.assert_allclose(BEHAVIOUR @ np.ones(2), 1.0)
    p_b = linear_mrp(env, GAMMA, policy=BEHAVIOUR, weighting=UNIFORM).transitions
    np.testing.assert_allclose(p_b, 1.0 / 7.0)  # b: next state uniform
    p_pi = linear_mrp(env, GAMMA, policy=TARGET, weighting=UNIFORM).transitions
    np.testing.assert_allclose(p_pi[:, 6], 1.0)  # π: always the lower state


def test_importance_weighted_td_expectation_is_semi_gradient_dp():
    """E_{s~d, a~b, s'}[ρ · semi-gradient] = the expected semi-gradient under π: TD and DP share one mean."""
    env, x, w = BairdEnv(), baird_features(), W0
    mean = np.zeros(8)
    for s in range(7):
        for a in range(2):
            rho = TARGET[s, a] / BEHAVIOUR[s, a]
            for s2 in range(7):
                prob = UNIFORM[s] * BEHAVIOUR[s, a] * env.transitions[a, s, s2]
                mean += prob * rho * semi_gradient_v(w, x[s], 0.0, x[s2], False, GAMMA)
    dp = expected_gradient(linear_mrp(env, GAMMA, policy=TARGET, weighting=UNIFORM), w, "semi")
    np.testing.assert_allclose(mean, dp, atol=1e-12)


def test_semi_gradient_dp_diverges_like_figure_11_2():
    w = run_dp(sweeps=1000)
    assert w.shape == (1001, 8)
    assert w[-1, 7] == pytest.approx(335.0, rel=0.01)  # S&B Fig. 11.2 (right): ≈ 335
    np.testing.assert_allclose(w[-1, :6], w[-1, 0])  # w1..w6 move together
    assert np.all(np.diff(w[500:, 7]) > 0)  # still growing, faster and faster
    assert w[-1, 7] - w[-2, 7] > w[501, 7] - w[500, 7]


def test_semi_gradient_off_policy_td_diverges_like_figure_11_2():
    runs = np.array([run_off_policy_td(steps=1000, seed=s)[-1] for s in range(100)])
    assert np.all(np.linalg.norm(runs, axis=1) > 10 * np.linalg.norm(W0))  # every seed diverges
    assert runs[:, 7].mean() == pytest.approx(345.0, rel=0.10)  # Fig. 11.2 (left): ≈ 345
    np.testing.assert_array_equal(run_off_policy_td(50, seed=3), run_off_policy_td(50, seed=3))


def test_on_policy_and_full_gradient_do_not_diverge():
    x = baird_features()
    v0 = np.abs(x @ W0).max()
    for w in (
        run_dp(sweeps=5000, on_policy=True),
        run_dp(sweeps=5000, gradient="full"),
        run_off_policy_td(steps=3000, seed=0, on_policy=True),
    ):
        assert np.abs(x @ w[-1]).max() < 0.25 * v0  # values shrink towards v = 0
    # the residual gradient descends the Bellman error monotonically
    mrp = linear_mrp(BairdEnv(), GAMMA, policy=TARGET, weighting=UNIFORM)
    w = run_dp(sweeps=300, gradient="full")
    be = [np.sum(UNIFORM * (mrp.transitions * mrp.td_errors(wk)).sum(1) ** 2) for wk in w]
    assert np.all(np.diff(be) <= 1e-12)
    assert ALPHA == 0.01 and GAMMA == 0.99


def test_run_td_accepts_a_gradient_function():
    env = gym.make("rlcourse/ASplit-v0")
    np.testing.assert_array_equal(
        run_td(env, semi_gradient_v, episodes=200, seed=4), run_td(env, "semi", episodes=200, seed=4)
    )
