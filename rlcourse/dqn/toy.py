"""Overestimation of max-Q by noise (Thrun & Schwartz 1993) and how double estimation removes it.

If the m actions at s' have equal true values and the estimates carry independent noise
Y_a ~ U(−ε, ε), then E[max_a Y_a] = ε (m − 1)/(m + 1), so the Q-learning target
r + γ max_a' Q(s', a') is too large by γ ε (m − 1)/(m + 1) on average. Selecting a' with one
estimate and evaluating it with an independent second one (double Q-learning) has bias 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def expected_overestimation(n_actions: int | np.ndarray, epsilon: float, gamma: float = 1.0):
    """γ ε (m − 1)/(m + 1): the mean excess of γ max_a over m iid U(−ε, ε) noises."""
    m = np.asarray(n_actions, dtype=float)
    return gamma * epsilon * (m - 1.0) / (m + 1.0)


def overestimation_toy(
    n_actions: Sequence[int] = (2, 4, 8, 16, 32, 64),
    epsilon: float = 1.0,
    gamma: float = 0.99,
    n_samples: int = 20_000,
    seed: int = 0,
) -> dict:
    """Monte Carlo of the target bias for the single (max) and the double estimator.

    Returns arrays over ``n_actions``: ``single`` = mean of γ max_a Y_a, ``double`` = mean of
    γ Y'_{argmax_a Y_a} with Y' an independent copy, their standard errors, and ``analytic``.
    """
    rng = np.random.default_rng(seed)
    ms = np.asarray(n_actions, dtype=int)
    single, double, se_single, se_double = (np.empty(len(ms)) for _ in range(4))
    for i, m in enumerate(ms):
        noise_a = rng.uniform(-epsilon, epsilon, size=(n_samples, m))
        noise_b = rng.uniform(-epsilon, epsilon, size=(n_samples, m))
        best = gamma * noise_a.max(axis=1)
        chosen = gamma * np.take_along_axis(noise_b, noise_a.argmax(axis=1)[:, None], axis=1)[:, 0]
        single[i], se_single[i] = best.mean(), best.std(ddof=1) / np.sqrt(n_samples)
        double[i], se_double[i] = chosen.mean(), chosen.std(ddof=1) / np.sqrt(n_samples)
    return {
        "n_actions": ms,
        "single": single,
        "double": double,
        "se_single": se_single,
        "se_double": se_double,
        "analytic": expected_overestimation(ms, epsilon, gamma),
        "epsilon": epsilon,
        "gamma": gamma,
    }
