"""Benchmark of lecture part 6's example 1: episodes to learn (mean over seeds) of the one-hot and the
18-feature coding on the task where the bias is right ("climb") and where it is wrong ("detour"), and the time
of ex5's learning check. The full run also times lecture 06 with nbclient.
"""

from __future__ import annotations

import time

import numpy as np

from rlcourse.bench import Figure
from rlcourse.inductive_bias import sixteen_states as ss
from rlcourse.no_free_lunch.bench import notebook_figures


def _example1_figures(quick: bool) -> list[Figure]:
    seeds = range(2) if quick else range(16)
    config = ss.QLearningConfig(n_episodes=20) if quick else ss.QLearningConfig()
    results = ss.run_example1(seeds=seeds, config=config)
    mean = {t: {c: float(np.mean(r["episodes_to_learn"])) for c, r in by.items()} for t, by in results.items()}
    onehot, feat = "one-hot (16)", "18 features"
    reference = f"{len(seeds)} seeds, {config.n_episodes} episodes (never learned counts {config.n_episodes + 1})"
    figures = []
    for task in ss.TASKS:
        for coding in (onehot, feat):
            figures.append(
                Figure(
                    f"example 1 '{task}': episodes to learn, {coding}", mean[task][coding], "episodes", "", reference
                )
            )
    if not quick:
        figures.append(
            Figure(
                "example 1 'climb' (bias right): 18 features / one-hot episodes",
                mean["climb"][feat] / mean["climb"][onehot],
                "",
                "< 1",
                "",
                mean["climb"][feat] < mean["climb"][onehot],
            )
        )
        figures.append(
            Figure(
                "example 1 'detour' (bias wrong): 18 features / one-hot episodes",
                mean["detour"][feat] / mean["detour"][onehot],
                "",
                "≥ 1",
                "",
                mean["detour"][feat] >= mean["detour"][onehot],
            )
        )
        start = time.perf_counter()
        check = ss.example1_learning_check(ss.example1_features)
        seconds = time.perf_counter() - start
        figures.append(
            Figure(
                f"example1_learning_check(example1_features) passed={check['passed']}: time",
                seconds,
                "s",
                "≤ 5",
                "q7 budget",
                seconds <= 5 and check["passed"],
            )
        )
    return figures


def run(quick: bool = False) -> list[Figure]:
    figures = _example1_figures(quick)
    if not quick:
        figures += notebook_figures("06_inductive_bias_rl.ipynb")
    return figures
