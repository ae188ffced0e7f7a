"""rlcourse/PlaceCellArena-v0, the experiment runner and the navigation plots."""

from dataclasses import replace

import gymnasium as gym
import matplotlib
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from matplotlib.figure import Figure

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.navigation import experiment as ne
from rlcourse.navigation import plots as pn

matplotlib.use("Agg")


@pytest.mark.parametrize("observation", ["gabor", "image"])
def test_check_env(observation):
    env = gym.make("rlcourse/PlaceCellArena-v0", observation=observation, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    obs, info = env.reset(seed=0)
    assert obs.shape == ((45, 200) if observation == "gabor" else (32, 360))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (360, 480, 3)
    assert env.action_space.n == 120


def test_reaching_the_goal_terminates_with_reward():
    env = gym.make("rlcourse/PlaceCellArena-v0", layout="empty")
    goal = env.unwrapped.arena.layout.goal_center
    env.reset(seed=1, options={"position": goal - [10.0, 0.0], "heading": 0.0})
    _, reward, terminated, truncated, info = env.step(0)  # 4 cm east: 6 cm from the centre, inside r = 7
    assert terminated and reward == 1.0 and not truncated and info["in_goal"]
    env.reset(seed=1, options={"position": goal - [20.0, 0.0]})
    assert env.step(0)[1:3] == (0.0, False)


def test_same_seed_same_observations():
    a, b = (gym.make("rlcourse/PlaceCellArena-v0") for _ in range(2))
    oa, ob = a.reset(seed=5)[0], b.reset(seed=5)[0]
    for action in (3, 50, 100):
        oa, ob = a.step(action)[0], b.step(action)[0]
    np.testing.assert_array_equal(oa, ob)


SMALL = ne.NavigationConfig(n_trials=3, exploration_steps=60, max_trial_steps=40, n_wavelengths=2, n_orientations=4)


def test_experiment_is_seeded_and_reports_latencies():
    first, again = ne.run_experiment(SMALL, seed=3), ne.run_experiment(SMALL, seed=3)
    np.testing.assert_array_equal(first.latencies, again.latencies)
    assert first.latencies.shape == (3,) and ((first.latencies >= 1) & (first.latencies <= 40)).all()
    assert (first.latencies[first.reached] >= first.shortest[first.reached]).all()  # never beats the shortest path
    assert first.n_cells >= SMALL.min_active and len(first.exploration) == 61
    assert first.action_cells.weights.shape == (120, first.n_cells)
    assert [len(t) for t in first.trajectories] == list(first.latencies + 1)


def test_ablation_configs():
    assert ne.ablation(SMALL, "no_ring").width == 0 and not ne.ablation(SMALL, "no_alignment").align
    assert ne.ablation(ne.NavigationConfig(), "few_filters").n_orientations < ne.NavigationConfig().n_orientations


def test_plots_return_figures():
    result = ne.run_experiment(SMALL, seed=0)
    from rlcourse.navigation.arena import Arena

    figures = [
        pn.plot_arena(ne.make_env(SMALL).arena.layout, result.trajectories),
        pn.plot_view(np.zeros((32, 360)), np.ones((45, 8))),
        pn.plot_view_cells(result, cells=[0]),
        pn.plot_needle_map(result, spacing=15.0),
        pn.plot_latency({"ring": [result], "no ring": [result]}),
        pn.plot_latency({"ring": [result]}, relative=True),
        pn.plot_top_view(Arena("office")),
        pn.plot_latency_ratios({"empty": [1.2, 1.4], "office": [2.0, 3.0]}),
        pn.plot_trial_frames(result, trial=0, n_frames=3),
    ]
    assert all(isinstance(f, Figure) for f in figures)
    animation = pn.animate_trial(result, trial=0, max_frames=4)
    assert "<script" in animation.to_jshtml()


def test_schedules_and_ablation_runner():
    assert ne.schedule(0.1, 0.01, 0, 20) == 0.1 and ne.schedule(0.1, 0.01, 19, 20) == pytest.approx(0.01)
    assert ne.schedule(0.1, None, 7, 20) == 0.1 and ne.schedule(0.0, 0.01, 7, 20) == 0.0
    runs = ne.run_ablations(replace(SMALL, n_trials=1), seeds=[0], names=("full", "no_ring"))
    assert list(runs) == ["full", "no_ring"] and runs["no_ring"][0].config.width == 0
    soft = ne.run_experiment(replace(SMALL, policy="softmax", beta=10.0, beta_final=100.0), seed=0)
    assert soft.action_cells.beta == pytest.approx(100.0)  # β reaches its final value in the last trial


def test_policy_latencies_and_trials_to_criterion():
    result = ne.run_experiment(SMALL, seed=2)
    latency, shortest = ne.policy_latencies(result, n_starts=2)
    assert latency.shape == shortest.shape == (2,) and (latency <= SMALL.max_trial_steps).all()
    greedy = ne.policy_latencies(result, n_starts=2, epsilon=0.0)[0]
    assert (result.action_cells.epsilon, result.action_cells.policy) == (SMALL.epsilon, SMALL.policy)  # restored
    assert greedy.shape == (2,)
    result.latencies, result.shortest = np.array([30, 9, 4, 12, 8]), np.array([5, 6, 4, 10, 5])
    assert ne.trials_to_criterion(result) == 2.0  # (9 + 4 + 12) ≤ 1.5 · (6 + 4 + 10)
    assert ne.trials_to_criterion(result, window=1) == 2.0
    result.latencies = np.array([30, 30, 30, 30, 30])
    assert ne.trials_to_criterion(result) == float("inf")


def test_the_robot_learns_a_navigation_map():
    """Default model, empty arena, 20 trials: latencies fall fourfold and most greedy directions point within 60° of
    the goal."""
    result = ne.run_experiment(ne.NavigationConfig(), seed=2)
    assert np.median(result.latencies[-4:]) * 4 < np.median(result.latencies[:4])  # measured 10.5 vs 400
    points, actions = ne.greedy_direction_map(result, spacing=8.0)
    from rlcourse.navigation.arena import action_direction

    to_goal = ne.make_env(result.config).arena.layout.goal_center - points
    cosine = (action_direction(actions) * to_goal).sum(1) / np.linalg.norm(to_goal, axis=1)
    assert np.mean(cosine > 0.5) >= 0.75  # measured 0.90 (seed 2, SARSA(λ), softmax); a random map gives 1/3
