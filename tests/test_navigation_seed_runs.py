"""Lecture 06 loads the navigation benchmark's per-seed runs instead of training them: the shipped file holds what
rlcourse.navigation.seed_runs computes from the seeds (one run is rerun and compared), and its medians are the
committed benchmark figures."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import ROOT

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
        (shipped.policy_ratio, shipped.learning_ratio, shipped.trials_to_criterion)
    )


def test_navigation_runs_save_and_load(tmp_path):
    config = replace(ne.NavigationConfig(), n_trials=2, exploration_steps=30, max_trial_steps=10)
    runs = seed_runs.run_conditions(config, [0], ("full",))
    assert runs["full"][0].trials_to_criterion == float("inf")  # stored as null
    seed_runs.save(config, runs, tmp_path / "runs.json")
    loaded_config, loaded = seed_runs.load(tmp_path / "runs.json")
    assert loaded_config == config and loaded["full"][0].trials_to_criterion == float("inf")
    np.testing.assert_array_equal(loaded["full"][0].latencies, runs["full"][0].latencies)


def test_the_benchmarks_seeds_0_9_figures_are_the_medians_of_the_shipped_runs():
    _, runs = seed_runs.load()
    figures = json.loads((ROOT / "data" / "bench" / "navigation.json").read_text())["figures"]
    where = "(median of 10 seeds, seeds 0-9)"
    expected = {
        f"escape latency after 20 trials / shortest path (learned policy, 10 starts per seed; {where[1:]}": seed_runs.median(
            runs["full"], "policy_ratio"
        ),
        f"the same while it goes on learning in those 10 trials {where}": seed_runs.median(
            runs["full"], "learning_ratio"
        ),
        f"trials until 3 trials take <= 1.5 x shortest, with ring generalisation {where}": seed_runs.median(
            runs["full"], "trials_to_criterion"
        ),
        f"trials until 3 trials take <= 1.5 x shortest, without ring generalisation {where}": seed_runs.median(
            runs["no_ring"], "trials_to_criterion"
        ),
        f"escape latency after 20 trials / shortest path, few_filters {where}": seed_runs.median(
            runs["few_filters"], "policy_ratio"
        ),
        f"trials until 3 trials take <= 1.5 x shortest, no_alignment {where}": seed_runs.median(
            runs["no_alignment"], "trials_to_criterion"
        ),
    }
    values = {f["name"]: f["value"] for f in figures}
    assert {name: values.get(name) for name in expected} == pytest.approx(expected)
