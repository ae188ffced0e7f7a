"""Lecture 06 loads the navigation benchmark's per-seed runs instead of training them: the shipped file holds what
rlcourse.navigation.seed_runs computes from the seeds (one run is rerun and compared)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rlcourse.navigation import experiment as ne
from rlcourse.navigation import seed_runs


def test_shipped_navigation_runs_are_the_benchmark_seeds_with_the_defaults():
    config, runs = seed_runs.load()
    assert config == ne.NavigationConfig()
    assert list(runs) == list(ne.ABLATIONS)
    assert all([r.seed for r in rs] == list(seed_runs.SEEDS) for rs in runs.values())


def test_retraining_a_shipped_navigation_run_gives_the_same_numbers():
    config, runs = seed_runs.load()
    shipped = runs["few_filters"][0]
    again = seed_runs.summarise(ne.run_experiment(ne.ablation(config, "few_filters"), shipped.seed))
    np.testing.assert_array_equal(again.latencies, shipped.latencies)
    np.testing.assert_array_equal(again.shortest, shipped.shortest)
    assert (again.policy_ratio, again.learning_ratio, again.trials_to_criterion) == pytest.approx(
        (shipped.policy_ratio, shipped.learning_ratio, shipped.trials_to_criterion))


def test_navigation_runs_save_and_load(tmp_path):
    config = replace(ne.NavigationConfig(), n_trials=2, exploration_steps=30, max_trial_steps=10)
    runs = seed_runs.run_conditions(config, [0], ("full",))
    assert runs["full"][0].trials_to_criterion == float("inf")  # stored as null
    seed_runs.save(config, runs, tmp_path / "runs.json")
    loaded_config, loaded = seed_runs.load(tmp_path / "runs.json")
    assert loaded_config == config and loaded["full"][0].trials_to_criterion == float("inf")
    np.testing.assert_array_equal(loaded["full"][0].latencies, runs["full"][0].latencies)
