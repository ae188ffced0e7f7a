"""The apprenticeship-learning package: terrain env, Q-learning vs SARSA, value iteration, projection and
max-margin apprenticeship learning, MaxEnt IRL; every check against a hand-computed or brute-force answer."""

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.apprenticeship import irl, maxent, tabular, terrain


def _expert(size: int, n_demos: int, horizon: int):
    problem = irl.terrain_expert(size, 0.99, n_demos, horizon, seed=0)
    return problem.next_state, problem.features, problem.q_expert, problem.demos


# --- the terrain grid -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("size", [2, 5, 25])
def test_terrain_env_passes_check_env(size):
    env = gym.make("rlcourse/TerrainGrid-v0", size=size, seed=0, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=1)
    assert env.render().shape[2] == 3 and env.render().dtype == np.uint8


def test_terrain_maps_follow_seeds():
    a = terrain.TerrainGridEnv(size=10, seed=3)
    b = terrain.TerrainGridEnv(size=10, seed=3)
    assert np.array_equal(a.terrain, b.terrain)
    b.reset(seed=4)
    assert not np.array_equal(a.terrain, b.terrain)
    a.reset(seed=4)
    assert np.array_equal(a.terrain, b.terrain)


def test_terrain_step_pays_punishment_and_goal():
    terr = np.array([[0, 3], [1, 2]])  # pavement, water / sand, forest (goal)
    env = terrain.TerrainGridEnv(terrain=terr, goal_reward=100.0)
    env.reset()
    assert env.step(0)[:3] == (0, -0.0, False)  # up: off the grid, stays on pavement
    assert env.step(1)[:3] == (1, -3.0, False)  # right: into water
    assert env.step(2)[:3] == (3, 100.0 - 2.0, True)  # down: the goal, on forest


@pytest.mark.parametrize(
    "bad",
    [
        dict(size=1),
        dict(size=0),
        dict(size=2.5),
        dict(terrain=np.zeros((2, 3), int)),
        dict(terrain=np.full((3, 3), 7)),
        dict(render_mode="human"),
    ],
)
def test_terrain_bad_input_says_what(bad):
    with pytest.raises(ValueError, match="size|terrain|render_mode"):
        terrain.TerrainGridEnv(**bad)


# --- Q-learning vs SARSA (Table 2.1) ------------------------------------------------------------------------------


def test_q_learning_finds_a_shortest_cheapest_path():
    terr = terrain.random_terrain(5, 0)
    path = tabular.greedy_path(terr, tabular.td_control(terr, "q", seed=0))
    assert path.reached and path.length == 9  # 2N − 1 cells, as every Q-learning path of Table 2.1
    # the cheapest monotone path (the goal reward makes any detour worse), by dynamic programming
    cost = terrain.PUNISHMENT[terr].astype(float)
    best = np.full((5, 5), np.inf)
    best[0, 0] = 0.0
    for r, c in itertools.product(range(5), range(5)):
        if (r, c) != (0, 0):
            best[r, c] = cost[r, c] + min(best[r - 1, c] if r else np.inf, best[r, c - 1] if c else np.inf)
    assert path.cost == best[-1, -1]


def test_td_control_same_seed_same_numbers():
    terr = terrain.random_terrain(6, 1)
    for method in ("q", "sarsa"):
        a = tabular.td_control(terr, method, n_episodes=500, seed=2)
        assert np.array_equal(a, tabular.td_control(terr, method, n_episodes=500, seed=2))
        assert not np.array_equal(a, tabular.td_control(terr, method, n_episodes=500, seed=3))


def test_table_row_reports_thesis_quantities():
    row = tabular.table_2_1_row(5, "q", seeds=range(3), n_episodes=2000)
    assert (row.path, row.solved, row.n_maps) == (9.0, 100.0, 3) and row.cost > 0


def test_td_control_bad_method():
    with pytest.raises(ValueError, match="'q'.*'sarsa'"):
        tabular.td_control(terrain.random_terrain(3, 0), "expected-sarsa")


# --- value iteration, feature expectations ------------------------------------------------------------------------


def test_value_iteration_on_a_hand_solved_grid():
    # 2×2 grid, reward 1 in the absorbing goal (state 3), γ = 1/2: V(3) = 1/(1 − γ) = 2, V(1) = V(2) = γ·2 = 1,
    # V(0) = γ·1 = 1/2; Q(0, up) = γ V(0) = 1/4 (bumps), Q(0, right) = γ V(1) = 1/2
    v, q = irl.value_iteration(terrain.grid_transitions(2), np.array([0.0, 0.0, 0.0, 1.0]), 0.5, tol=1e-13)
    assert np.allclose(v, [0.5, 1.0, 1.0, 2.0], atol=1e-12)
    assert np.allclose(q[0], [0.25, 0.5, 0.5, 0.25], atol=1e-12)


def test_feature_expectations_hand_computed():
    phi = np.eye(3)
    demos = np.array([[0, 1, 2], [2, 2, 2]])  # γ = 1/2: (1, 1/2, 1/4) and (0, 0, 7/4) → mean
    assert np.allclose(irl.feature_expectations(demos, phi, 0.5), [0.5, 0.25, 1.0])
    # the exact (model-based) ones of the policy that made the demonstrations agree
    next_state = np.array([[1, 1], [2, 2], [2, 2]])
    start = irl.start_distribution(demos, 3)
    mu = irl.policy_feature_expectations(next_state, np.zeros(3, int), phi, start, 0.5, horizon=3)
    assert np.allclose(mu, [0.5, 0.25, 1.0])


@pytest.mark.parametrize(
    "demos, match", [(np.zeros(5, int), "int array"), (np.zeros((2, 3)), "int array"), (np.full((2, 3), 9), "outside")]
)
def test_bad_demonstrations_say_what(demos, match):
    with pytest.raises(ValueError, match=match):
        irl.feature_expectations(demos, np.eye(3), 0.9)


def test_bad_mdp_says_what():
    with pytest.raises(ValueError, match="reward must have shape"):
        irl.value_iteration(terrain.grid_transitions(2), np.zeros(3), 0.9)
    with pytest.raises(ValueError, match="gamma"):
        irl.value_iteration(terrain.grid_transitions(2), np.zeros(4), 1.0)
    with pytest.raises(ValueError, match="features must have shape"):
        irl.apprenticeship_learning(terrain.grid_transitions(2), np.eye(3), np.zeros((1, 2), int), 0.9)
    with pytest.raises(ValueError, match="method"):
        irl.apprenticeship_learning(terrain.grid_transitions(2), np.eye(4), np.zeros((1, 2), int), 0.9, "svm")


# --- projection and max-margin ------------------------------------------------------------------------------------


def test_projection_step_hand_computed():
    # from μ̄ = (1, 0) towards μ = (0, 1): the closest point of that line to μ_E = (1, 1) is (1/2, 1/2)
    assert np.allclose(irl.projection_step(np.array([1.0, 0]), np.array([0.0, 1]), np.array([1.0, 1])), [0.5, 0.5])
    assert np.allclose(irl.projection_step(np.array([0.0, 0]), np.array([4.0, 0]), np.array([1.0, 1])), [1.0, 0])
    same = np.array([1.0, 2.0])
    assert np.array_equal(irl.projection_step(same, same, np.zeros(2)), same)


def test_max_margin_known_answer():
    # two policies' μ at (1, 0), (0, 1), expert at (1, 1): w = (1, 1)/√2, margin = distance to the segment = 1/√2
    w, t = irl.max_margin_step(np.array([[1.0, 0], [0, 1]]), np.array([1.0, 1]))
    assert np.allclose(w, np.array([1, 1]) / np.sqrt(2)) and np.isclose(t, 1 / np.sqrt(2))
    # a dominated third point changes nothing; the nearest point may be a vertex
    w, t = irl.max_margin_step(np.array([[1.0, 0], [0, 1], [-1, -1]]), np.array([1.0, 1]))
    assert np.isclose(t, 1 / np.sqrt(2))
    w, t = irl.max_margin_step(np.array([[2.0, 0], [3, 1]]), np.array([0.0, 0]))
    assert np.allclose(w, [-1, 0]) and np.isclose(t, 2.0)


def _brute_force_distance(points, target):
    """Distance from target to the convex hull: the best feasible affine projection over every support set."""
    best = np.inf
    for r in range(1, len(points) + 1):
        for support in itertools.combinations(range(len(points)), r):
            p = points[list(support)] - target
            system = np.block([[p @ p.T, np.ones((r, 1))], [np.ones((1, r)), np.zeros((1, 1))]])
            if abs(np.linalg.det(system)) < 1e-12:
                continue
            alpha = np.linalg.solve(system, np.append(np.zeros(r), 1.0))[:-1]
            if np.all(alpha >= -1e-12):
                best = min(best, float(np.linalg.norm(alpha @ p)))
    return best


def test_min_norm_point_against_brute_force_and_margin_conditions():
    rng = np.random.default_rng(0)
    for _ in range(60):
        points, target = rng.normal(size=(rng.integers(1, 7), 3)), 2 * rng.normal(size=3)
        lam = irl.min_norm_point(points, target)
        assert np.all(lam >= 0) and np.isclose(lam.sum(), 1.0)
        assert np.isclose(np.linalg.norm(lam @ points - target), _brute_force_distance(points, target), atol=1e-9)
        w, t = irl.max_margin_step(points, target)  # every constraint w·μ_E ≥ w·μ_j + t holds
        assert np.all(w @ target - points @ w >= t - 1e-9)


def test_min_norm_point_bad_shapes():
    with pytest.raises(ValueError, match="points must have shape"):
        irl.min_norm_point(np.zeros((3, 2)), np.zeros(3))


@pytest.mark.parametrize("method", irl.METHODS)
def test_apprenticeship_matches_the_expert(method):
    next_state, phi, q, demos = _expert(8, n_demos=10, horizon=300)
    result = irl.apprenticeship_learning(next_state, phi, demos, 0.99, method=method, epsilon=1e-3, seed=0)
    mu_expert = irl.feature_expectations(demos, phi, 0.99)
    values = result.mus @ irl.EXPERT_WEIGHTS
    assert result.margins[-1] <= 1e-3 and len(result.margins) < 100
    assert result.mixture @ values >= 0.99 * (mu_expert @ irl.EXPERT_WEIGHTS)
    again = irl.apprenticeship_learning(next_state, phi, demos, 0.99, method=method, epsilon=1e-3, seed=0)
    assert np.array_equal(again.mus, result.mus) and again.margins == result.margins


# --- MaxEnt IRL ---------------------------------------------------------------------------------------------------


def test_soft_value_iteration_and_visitation_are_distributions():
    next_state = terrain.grid_transitions(3)
    policies = maxent.soft_value_iteration(next_state, np.arange(9.0), horizon=5)
    assert policies.shape == (4, 9, 4) and np.allclose(policies.sum(axis=2), 1.0)
    visits = maxent.state_visitation(next_state, policies, np.full(9, 1 / 9))
    assert visits.shape == (5, 9) and np.allclose(visits.sum(axis=1), 1.0)
    # one step from the top-left corner with a zero reward: up and left bump (stay), right and down move
    flat = maxent.soft_value_iteration(next_state, np.zeros(9), horizon=2)
    d = maxent.state_visitation(next_state, flat, np.eye(9)[0])
    assert np.allclose(d[1, [0, 1, 3]], [0.5, 0.25, 0.25])


def test_maxent_gradient_is_the_log_likelihood_gradient():
    size = 3
    next_state, phi = terrain.grid_transitions(size), terrain.terrain_features(terrain.random_terrain(size, 1))
    demos = np.array([[0, 1, 4, 5, 8], [3, 4, 7, 8, 8], [0, 0, 3, 6, 7]])
    for seed in range(3):
        theta = np.random.default_rng(seed).normal(size=phi.shape[1])
        h = 1e-6
        finite = [
            (
                maxent.log_likelihood(theta + e, next_state, phi, demos)
                - maxent.log_likelihood(theta - e, next_state, phi, demos)
            )
            / (2 * h)
            for e in h * np.eye(len(theta))
        ]
        assert np.allclose(maxent.maxent_gradient(theta, next_state, phi, demos), finite, atol=1e-7)


def test_maxent_recovers_the_experts_behaviour():
    next_state, phi, q, demos = _expert(8, n_demos=30, horizon=30)
    result = maxent.maxent_irl(next_state, phi, demos, learning_rate=5.0, n_iter=150)
    visited = np.setdiff1d(np.unique(demos), [63])
    assert irl.policy_agreement(result.policy, q, visited) >= 0.95
    assert result.gradient_norms[-1] < 0.2 * result.gradient_norms[0]
    # pavement is recovered as better than debris, the goal as better than the average cell
    assert result.theta[0] > result.theta[4] and result.theta[5] > 0


def test_maxent_bad_input_says_what():
    next_state, phi = terrain.grid_transitions(2), np.eye(4)
    with pytest.raises(ValueError, match="theta must have shape"):
        maxent.maxent_gradient(np.zeros(3), next_state, phi, np.array([[0, 1]]))
    with pytest.raises(ValueError, match="at least 2 states"):
        maxent.maxent_gradient(np.zeros(4), next_state, phi, np.array([[0]]))
    with pytest.raises(ValueError, match="does not allow"):
        maxent.log_likelihood(np.zeros(4), next_state, phi, np.array([[0, 3]]))  # a diagonal jump
