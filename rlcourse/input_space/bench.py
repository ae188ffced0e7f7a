"""Benchmark of course part 1: SARSA(λ) with RBF features on Mountain Car (issue 2, "Figures").

* learning without the 200-step cap (as Sutton & Barto Fig. 10.2), mean over 20 runs: steps per episode
  over episodes 1–50 and 91–100;
* the greedy policy after 300 training episodes on the registered ``MountainCar-v0`` (200-step cap),
  mean return over 100 episodes, for 5 independent training runs;
* speed: the lecture's 100-run × 500-episode learning curve with the batch learner, beside the plain
  one-run-at-a-time gymnasium loop (a few runs timed, extrapolated to 100);
* the exercise's learning check (ex1 q5) with the reference functions: statistic and time.

Configuration: :func:`rlcourse.input_space.mountain_car.default_features` (Gaussian RBF on 6 × 6 and 20 × 20 grids,
σ = 0.8 cell) and :data:`rlcourse.input_space.mountain_car.SARSA_LAMBDA` (λ = 0.95, replacing traces, α = 1 per unit ‖φ‖₁,
γ = 1, ε = 0, Q = 0 at the start). Training seed 0 throughout; evaluation resets seeded 100 + run.
"""

from __future__ import annotations

import resource

import numpy as np

from rlcourse.bench import Figure
from rlcourse.input_space import features as F
from rlcourse.input_space import linear as L
from rlcourse.input_space import mountain_car as mc
from rlcourse.policies import epsilon_greedy


def _learning(n_runs: int, episodes: int) -> list[Figure]:
    steps = mc.learning_curves(n_runs, episodes, seed=0).astype(float)
    first = steps[:, :50].mean()
    late = steps[:, 90:100].mean() if episodes >= 100 else steps[:, -10:].mean()
    late_name = "91-100" if episodes >= 100 else f"{episodes - 9}-{episodes}"
    return [
        Figure(
            f"steps/episode, episodes 1-{min(50, episodes)}, no step cap (mean of {n_runs} runs)",
            first,
            "steps",
            "<= 180",
            "Sutton & Barto Fig. 10.2 tile coding: ~222 best n-step",
            first <= 180,
        ),
        Figure(
            f"steps/episode, episodes {late_name}, no step cap (mean of {n_runs} runs)",
            late,
            "steps",
            "<= 135",
            "Sutton & Barto Fig. 10.2: ~140 at episode 100",
            late <= 135,
        ),
    ]


def _greedy(n_runs: int, train_episodes: int, eval_episodes: int) -> list[Figure]:
    result = mc.train_sarsa_lambda(n_runs, train_episodes, seed=0)
    returns = np.array(
        [
            mc.greedy_evaluation(result.weights[k], result.features, eval_episodes, seed=100 + k).mean()
            for k in range(n_runs)
        ]
    )
    what = f"greedy return on MountainCar-v0 after {train_episodes} training episodes, {eval_episodes} episodes"
    return [
        Figure(
            f"{what} (mean of {n_runs} runs)",
            returns.mean(),
            "",
            ">= -110",
            "gymnasium reward_threshold -110",
            bool(returns.mean() >= -110),
        ),
        Figure(
            f"{what} (worst of {n_runs} runs)",
            returns.min(),
            "",
            "",
            "per run: " + ", ".join(f"{r:.1f}" for r in returns),
        ),
    ]


def _cpu_seconds() -> float:
    """CPU time of this process and its finished children (user + system)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _speed(n_runs: int, episodes: int, n_jobs: int, plain_runs: int, plain_episodes: int) -> list[Figure]:
    cpu = _cpu_seconds()
    steps, batch_s = mc.time_it(mc.learning_curves, n_runs, episodes, seed=0, n_jobs=n_jobs)
    cpu = _cpu_seconds() - cpu
    env = mc.make_env(max_episode_steps=10_000)
    plain, plain_s = mc.time_it(
        lambda: [mc.train_sarsa_lambda_plain(env, episodes=plain_episodes, seed=k) for k in range(plain_runs)]
    )
    env.close()
    # extrapolate by environment steps, so that fewer timed runs or episodes are not under-counted
    plain_steps = sum(int(p.steps.sum()) for p in plain)
    plain_est = plain_s / plain_steps * steps.sum()
    return [
        Figure(
            f"time: batch SARSA(lambda), {n_runs} runs x {episodes} episodes, {n_jobs} processes "
            f"({int(steps.sum())} env steps), wall clock",
            batch_s,
            "s",
            "<= 60",
            "the machine's 2 cores, shared with other work",
            batch_s <= 60,
        ),
        Figure(
            "CPU time of that run, all processes",
            cpu,
            "s",
            "",
            f"{cpu / max(n_jobs, 1):.0f} s of wall clock with {n_jobs} free cores",
        ),
        Figure(
            f"time: plain one-run gymnasium loop, same work (extrapolated from {plain_runs} run(s) x "
            f"{plain_episodes} episodes, {plain_steps} steps)",
            plain_est,
            "s",
            "",
            f"{plain_est / batch_s:.0f}x the batch wall clock",
        ),
        Figure(
            f"steps/episode, episodes {episodes - 9}-{episodes} of that curve (mean of {n_runs} runs)",
            float(steps[:, -10:].mean()),
            "steps",
            "",
            "Sutton & Barto Fig. 10.2: 110-150 by episodes 300-500",
        ),
    ]


def _learning_check(seeds: tuple[int, ...], episodes: int) -> list[Figure]:
    cfg = mc.LEARNING_CHECK
    steps, seconds = mc.time_it(
        mc.learning_check, F.rbf_features, L.q_values, epsilon_greedy, L.sarsa_update, seeds=seeds, episodes=episodes
    )
    stat = mc.learning_statistic(steps)
    return [
        Figure(
            f"ex1 q5 learning check, references: mean steps, last {cfg.last} of {episodes} episodes, "
            f"seeds {list(seeds)}",
            stat,
            "steps",
            f"<= {cfg.threshold:g}",
            "wrong updates: 700-1000",
            stat <= cfg.threshold,
        ),
        Figure("ex1 q5 learning check, references: time", seconds, "s", "<= 8", "one core", seconds <= 8),
    ]


def run(quick: bool = False) -> list[Figure]:
    if quick:  # a smoke test: tiny configurations, whose values say nothing about the goals
        figures = _learning(4, 20) + _greedy(1, 20, 5) + _speed(4, 20, 1, 1, 5) + _learning_check((0,), 12)
        for f in figures:
            f.name, f.ok = f"[quick] {f.name}", None
        return figures
    return (
        _learning(20, 100)
        + _greedy(5, 300, 100)
        + _speed(100, 500, 2, 2, 500)
        + _learning_check(mc.LEARNING_CHECK.seeds, mc.LEARNING_CHECK.episodes)
    )
