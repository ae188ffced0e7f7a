"""Tests of RL example 1: the 16-state board, its codings and linear Q-learning (rlcourse.inductive_bias.sixteen_states)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.inductive_bias import sixteen_states as ss
from rlcourse.inductive_bias.sixteen_states import (
    DIRECTIONS,
    GOAL,
    TASKS,
    answer_five_questions,
    distance_to_goal,
    example1_features,
    example1_learning_check,
    feature_table,
    greedy_path_lengths,
    linear_q_learning,
    onehot_features,
    q_learning_update,
    run_example1,
    state_z,
    transition_table,
)

OPPOSITE = {"E": "W", "W": "E", "NE": "SW", "SW": "NE", "NW": "SE", "SE": "NW"}


@pytest.mark.parametrize("task", TASKS)
def test_env_passes_gymnasium_checker(task):
    env = gym.make("rlcourse/SixteenStates-v0", task=task)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.max_episode_steps == ss.MAX_EPISODE_STEPS
    assert env.observation_space.n == 17 and env.action_space.n == 6


def test_board_has_16_states_up_to_6_actions_and_hexagonal_geometry():
    table = transition_table("climb")
    assert table.shape == (16, 6)
    n_actions = (table >= 0).sum(axis=1)
    assert n_actions.max() == 6 and n_actions.min() >= 2  # 'up to 6 actions per state'
    assert (n_actions == 6).sum() == 4 + 2  # interior cells + top-row cells next to the goal
    for task in TASKS:  # every move can be undone
        table = transition_table(task)
        for s in range(16):
            for a, direction in enumerate(DIRECTIONS):
                t = table[s, a]
                if 0 <= t < GOAL:
                    assert transition_table(task)[t, DIRECTIONS.index(OPPOSITE[direction])] == s


def test_z_is_the_row_height():
    assert state_z(0) == -1.0 and state_z(15) == 1.0
    np.testing.assert_allclose(state_z(np.array([4, 8])), [-1 / 3, 1 / 3])


def test_shortest_paths_by_hand():
    np.testing.assert_array_equal(distance_to_goal("climb")[:16], np.repeat([4, 3, 2, 1], 4))
    # detour from 12: 12 → 9 → 5 → 2 (under the wall) → 6 → 10 → 14 → goal
    detour = distance_to_goal("detour")
    assert detour[12] == detour[13] == 7
    path = [12, 9, 5, 2, 6, 10, 14]
    assert [detour[s] for s in path] == [7, 6, 5, 4, 3, 2, 1]
    assert transition_table("detour")[13, DIRECTIONS.index("E")] == -1  # the wall


def test_step_rewards_only_the_goal_and_bumps_keep_the_state():
    env = gym.make("rlcourse/SixteenStates-v0")
    state, info = env.reset(seed=0, options={"start": 12})
    assert state == 12 and info["z"] == 1.0
    np.testing.assert_array_equal(info["action_mask"], [1, 1, 1, 0, 1, 1])
    state, reward, terminated, truncated, info = env.step(DIRECTIONS.index("W"))  # off the board
    assert (state, reward, terminated) == (12, 0.0, False)
    state, reward, terminated, truncated, info = env.step(DIRECTIONS.index("E"))
    assert (state, reward, terminated) == (13, 0.0, False)
    state, reward, terminated, truncated, info = env.step(DIRECTIONS.index("NW"))
    assert (state, reward, terminated, truncated) == (GOAL, 1.0, True, False)
    assert info["action_mask"].sum() == 0


def test_resets_start_on_the_start_edge_reproducibly():
    for task in TASKS:
        env = gym.make("rlcourse/SixteenStates-v0", task=task)
        starts = [env.reset(seed=seed)[0] for seed in range(30)]
        assert set(starts) == set(ss.start_states(task))
        assert starts == [env.reset(seed=seed)[0] for seed in range(30)]


def test_time_limit_truncates():
    env = gym.make("rlcourse/SixteenStates-v0")
    env.reset(seed=0, options={"start": 0})
    for _ in range(ss.MAX_EPISODE_STEPS):
        _, _, terminated, truncated, _ = env.step(DIRECTIONS.index("W"))
    assert truncated and not terminated


def test_render_ansi_shows_agent_and_wall():
    env = gym.make("rlcourse/SixteenStates-v0", task="detour", render_mode="ansi")
    env.reset(seed=0, options={"start": 13})
    text = env.render()
    assert "@" in text and "|" in text and "goal" in text


def test_example1_features_are_the_lecture_coding():
    x = example1_features(5, state_z(5))
    assert x.shape == (18,)
    expected = np.zeros(18)
    expected[5] = 1.0
    expected[16] = 0.5 * (state_z(5) + 1.0)  # = 1/3
    expected[17] = 0.1
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-15)
    assert example1_features(0, -1.0)[16] == 0.0 and example1_features(15, 1.0)[16] == 1.0
    np.testing.assert_array_equal(onehot_features(7, 0.0), np.eye(16)[7])
    with pytest.raises(ValueError):
        example1_features(16, 1.0)
    table = feature_table(example1_features)
    assert table.shape == (17, 18) and not table[GOAL].any()


def test_q_learning_update_by_hand():
    weights = np.zeros((6, 3))
    x, x_next = np.array([1.0, 0.0, 0.5]), np.array([0.0, 1.0, 0.5])
    weights[2] = [0.0, 2.0, 0.0]  # Q(s', a=2) = 2
    mask_next = np.array([1, 1, 1, 0, 0, 0])
    delta = q_learning_update(weights, x, 0, 0.5, x_next, mask_next, False, alpha=0.1, gamma=0.9)
    assert delta == pytest.approx(0.5 + 0.9 * 2.0)  # Q(s, a=0) was 0
    np.testing.assert_allclose(weights[0], 0.1 * 2.3 * x)
    delta = q_learning_update(weights, x, 0, 1.0, x_next, mask_next, True, alpha=0.1, gamma=0.9)
    assert delta == pytest.approx(1.0 - 0.23 * 1.25)  # terminal: no bootstrap
    weights = np.zeros((6, 2))
    weights[3] = [0.0, 100.0]  # the best action, but unavailable in s'
    q_learning_update(weights, np.array([1.0, 0.0]), 0, 0.0, np.array([0.0, 1.0]), mask_next, False, 1.0, 1.0)
    assert weights[0, 0] == 0.0


@pytest.mark.parametrize("task", TASKS)
def test_one_hot_q_learning_converges_to_the_optimal_q_values(task):
    # Off-policy: a uniformly random behaviour (ε = 1) still learns Q*(s, a) = γ^d(s') (1 on entering the goal).
    config = ss.QLearningConfig(n_episodes=600, epsilon=1.0, alpha=0.5)
    result = linear_q_learning(onehot_features, task, seed=0, config=config)
    table, distance = transition_table(task), distance_to_goal(task)
    q_star = np.where(table == GOAL, 1.0, config.gamma ** distance[np.maximum(table, 0)])
    q = result["weights"].T  # (16, 6): one-hot weights are the Q-table
    available = table >= 0
    np.testing.assert_allclose(np.where(available, q, 0), np.where(available, q_star, 0), atol=1e-4)
    assert (greedy_path_lengths(result["weights"], feature_table(onehot_features), task) == distance[:16]).all()


def test_learning_is_deterministic_for_a_seed():
    a = linear_q_learning(example1_features, "detour", seed=3)
    b = linear_q_learning(example1_features, "detour", seed=3)
    np.testing.assert_array_equal(a["steps"], b["steps"])
    np.testing.assert_array_equal(a["weights"], b["weights"])


def test_the_18_features_help_where_the_bias_is_right_and_not_where_it_is_wrong():
    check = example1_learning_check(example1_features)
    assert check["passed"], check
    mean = check["episodes_to_learn"]
    assert mean["climb"]["features"] < 0.5 * mean["climb"]["one-hot"]
    assert mean["detour"]["features"] > mean["detour"]["one-hot"]
    # the tabular coding is no better than itself, so it does not pass
    assert not example1_learning_check(onehot_features)["passed"]


def test_run_example1_shapes():
    results = run_example1(seeds=[0, 1], config=ss.QLearningConfig(n_episodes=5))
    assert set(results) == set(TASKS)
    for by_coding in results.values():
        for r in by_coding.values():
            assert r["steps"].shape == (2, 5) and r["episodes_to_learn"].shape == (2,)


def test_five_questions_answered_from_the_model():
    climb, detour = answer_five_questions("climb"), answer_five_questions("detour")
    q1, q2, q3, q4, q5 = ss.FIVE_QUESTIONS
    assert climb[q1]["answer"] == "yes" and climb[q2]["answer"] == "yes"
    assert detour[q2]["answer"] == "no"
    assert "100%" in climb[q2]["evidence"] and "50%" in detour[q2]["evidence"]
    assert climb[q3]["answer"] == detour[q3]["answer"] == "only in one goal state"
    assert "ring" in climb[q5]["answer"]


def test_board_and_curve_plots_return_figures():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from rlcourse.inductive_bias import plots

    results = run_example1(seeds=[0], config=ss.QLearningConfig(n_episodes=3))
    assert isinstance(plots.plot_board("detour"), Figure)
    assert isinstance(plots.plot_example1_curves(results), Figure)
