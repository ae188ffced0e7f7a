"""Benchmark of the apprenticeship-learning part: Table 2.1 (Q-learning vs SARSA) beside the thesis, apprenticeship
learning (projection, max-margin) on 16×16 and 64×64 terrain grids, MaxEnt IRL's recovered behaviour, the figures.

``rlcourse bench apprenticeship`` prints every figure beside its goal and reference.
"""

from __future__ import annotations

import time

import numpy as np

from rlcourse.apprenticeship import irl, maxent, plots, tabular
from rlcourse.bench import Figure

THESIS = "thesis Table 2.1"


def _table(sizes: tuple[int, ...], seeds: range, n_episodes: int) -> list[Figure]:
    figures = []
    for size in sizes:
        thesis = tabular.THESIS_TABLE_2_1[size]
        runs = [("q", 1.0, "Q-learning", thesis["q"]), ("sarsa", 1.0, "SARSA", thesis["sarsa"]),
                ("sarsa", 0.5, "SARSA at α = 0.5 (not the thesis's α)", None)]  # fmt: skip
        for method, alpha, label, ref in runs:
            start = time.perf_counter()
            row = tabular.table_2_1_row(size, method, 0.8, alpha, seeds, n_episodes)
            seconds = (time.perf_counter() - start) / len(seeds)
            name = f"{size}×{size} {label}, γ=0.8, {len(seeds)} maps"
            shortest = 2 * size - 1
            figures += [
                Figure(f"{name}: path cells", row.path, "", f"= {shortest} (shortest)" if method == "q" else "",
                       f"{THESIS}: {ref[0]}" if ref else "", row.path == shortest if method == "q" else None),
                Figure(f"{name}: path cost", row.cost, "", "", f"{THESIS}: {ref[1]}" if ref else ""),
                Figure(f"{name}: maps whose greedy path reaches the goal", row.solved, "%",
                       "= 100" if method == "q" else "", f"{THESIS}: {ref[2]}" if ref else "",
                       row.solved == 100 if method == "q" else None),
                Figure(f"{name}: time per map", seconds, "s"),
            ]  # fmt: skip
    return figures


def _apprenticeship(size: int, epsilon: float, max_iter: int) -> tuple[list[Figure], dict, irl.ExpertProblem]:
    problem = irl.terrain_expert(size, gamma=0.99, n_demos=50, horizon=1000, seed=0)
    expert_value = irl.feature_expectations(problem.demos, problem.features, 0.99) @ irl.EXPERT_WEIGHTS
    figures, results = [], {}
    for method in irl.METHODS:
        start = time.perf_counter()
        result = irl.apprenticeship_learning(
            problem.next_state, problem.features, problem.demos, 0.99, method, epsilon, max_iter, seed=0
        )
        seconds = time.perf_counter() - start
        values = result.mus @ irl.EXPERT_WEIGHTS / expert_value
        results[method] = result
        name = f"{size}×{size} {method}, γ=0.99, 50 demos"
        figures += [
            Figure(f"{name}: selected mixture's value / expert's ({len(result.margins)} iterations, final margin "
                   f"{result.margins[-1]:.2g})", result.mixture @ values, "", "≥ 0.99",
                   "Abbeel & Ng 2004: within ε of the expert", result.mixture @ values >= 0.99),
            Figure(f"{name}: best single iterate's value / expert's", values[result.best_iterate], "", "",
                   "the selection step: pick an iterate"),
            Figure(f"{name}: time", seconds, "s"),
        ]  # fmt: skip
    return figures, results, problem


def _maxent(size: int, horizon: int, n_iter: int) -> tuple[list[Figure], maxent.MaxEntResult, irl.ExpertProblem]:
    problem = irl.terrain_expert(size, gamma=0.99, n_demos=50, horizon=horizon, seed=0)
    start = time.perf_counter()
    result = maxent.maxent_irl(problem.next_state, problem.features, problem.demos, learning_rate=5.0, n_iter=n_iter)
    seconds = time.perf_counter() - start
    visited = np.setdiff1d(np.unique(problem.demos), [size * size - 1])
    agreement = irl.policy_agreement(result.policy, problem.q_expert, visited)
    return [
        Figure(f"{size}×{size} MaxEnt IRL ({len(result.gradient_norms)} steps): expert-optimal "
               f"actions on the {len(visited)} states the expert visits", 100 * agreement, "%", "≥ 95",
               "Ziebart et al. 2008: recovers the demonstrated behaviour", agreement >= 0.95),
        Figure(f"{size}×{size} MaxEnt IRL: time", seconds, "s"),
    ], result, problem  # fmt: skip


def _plot_time(expert: irl.ExpertProblem, results: dict, learner: irl.ExpertProblem, theta: np.ndarray) -> Figure:
    """Time to draw the four figures: ``expert`` and ``results`` of apprenticeship learning, MaxEnt's θ on ``learner``."""
    expert_value = irl.feature_expectations(expert.demos, expert.features, 0.99) @ irl.EXPERT_WEIGHTS
    q = tabular.td_control(learner.terrain, "q", n_episodes=2000, seed=0)
    start = time.perf_counter()
    plots.plot_terrain_paths(learner.terrain, {"Q-learning": tabular.greedy_path(learner.terrain, q).cells})
    plots.plot_reward_maps(learner.terrain, {"expert's w*": irl.EXPERT_WEIGHTS, "MaxEnt θ": theta})
    plots.plot_margins(results)
    plots.plot_values(results, irl.EXPERT_WEIGHTS, expert_value)
    seconds = time.perf_counter() - start
    return Figure(
        "plots: terrain paths, reward maps, margins, values (all four)", seconds, "s", "≤ 5", "", seconds <= 5
    )


def run(quick: bool = False) -> list[Figure]:
    figures = _table((5,) if quick else (5, 10, 15, 25), range(2) if quick else range(10), 2000 if quick else 10_000)
    for size in (8,) if quick else (16, 64):
        found, results, expert = _apprenticeship(size, epsilon=1e-3, max_iter=20 if quick else 100)
        figures += found
    for size, horizon in ((8, 30),) if quick else ((16, 60), (32, 100)):
        found, result, learner = _maxent(size, horizon, n_iter=50 if quick else 300)
        figures += found
    return [*figures, _plot_time(expert, results, learner, result.theta)]
