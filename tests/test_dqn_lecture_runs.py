"""Lecture 04 loads its training runs instead of training them: the shipped file holds what
rlcourse.dqn.lecture_runs computes from the seeds (one run is retrained and compared)."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.dqn import DQNConfig, lecture_runs, train_dqn

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def assert_same_run(again, shipped):
    assert (again.seed, again.config, again.solved_step) == (shipped.seed, shipped.config, shipped.solved_step)
    for field in lecture_runs._ARRAYS:
        np.testing.assert_allclose(getattr(again, field), getattr(shipped, field), rtol=1e-6, err_msg=field)


def test_shipped_dqn_runs_are_the_lecture_specs():
    runs = lecture_runs.load()
    assert list(runs) == list(lecture_runs.specs())
    for name, (config, seeds, _) in lecture_runs.specs().items():
        assert [(r.seed, r.config) for r in runs[name]] == [(s, config) for s in seeds], name
    assert runs["shipped DQN"][0].solved_step is not None  # section 7 shows a solved run


def test_retraining_a_shipped_dqn_run_gives_the_same_numbers():
    config, seeds, kwargs = lecture_runs.specs()["no replay"]
    assert_same_run(train_dqn(config, seeds[0], progress=False, **kwargs), lecture_runs.load()["no replay"][0])


def test_dqn_runs_save_and_load(tmp_path):
    run = train_dqn(
        DQNConfig(
            total_steps=300, learning_starts=100, train_every=100, gradient_steps=2, n_fixed_states=20, log_every=100
        ),
        seed=3,
        eval_every=300,
        eval_episodes=2,
        progress=False,
    )
    lecture_runs.save({"tiny": [run]}, tmp_path / "runs.npz")
    assert_same_run(lecture_runs.load(tmp_path / "runs.npz")["tiny"][0], run)
