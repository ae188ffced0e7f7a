"""ex6 hooks: run_experiment(functions=...) uses the given five functions in place of the library's."""

import types
from dataclasses import replace

import numpy as np
import pytest

from rlcourse.navigation import action_cells as ac
from rlcourse.navigation import experiment as ne
from rlcourse.navigation import gabor as ng
from rlcourse.navigation import view_cells as vc

SMALL = ne.NavigationConfig(n_trials=4, exploration_steps=60, max_trial_steps=40, n_wavelengths=2, n_orientations=4)
REFERENCES = {
    "gabor_kernel": ng.gabor_kernel,
    "gabor_amplitudes": ng.gabor_amplitudes,
    "best_rotation": vc.best_rotation,
    "should_recruit": vc.should_recruit,
    "ring_update": ac.ring_update,
}


def _copy(f):
    """The same code as a new function object (what a student submitting the reference would give)."""
    return types.FunctionType(f.__code__, f.__globals__, f.__name__, f.__defaults__, f.__closure__)


@pytest.mark.parametrize("neighbours", [1.0, 0.5])
def test_library_functions_passed_explicitly_give_the_default_run(neighbours):
    config = replace(SMALL, neighbours=neighbours)
    default = ne.run_experiment(config, seed=1)
    hooked = ne.run_experiment(config, seed=1, functions={k: _copy(f) for k, f in REFERENCES.items()})
    np.testing.assert_array_equal(hooked.latencies, default.latencies)
    assert hooked.n_cells == default.n_cells
    np.testing.assert_allclose(hooked.action_cells.weights, default.action_cells.weights, rtol=1e-3, atol=1e-6)


def test_withheld_references_are_never_called(monkeypatch):
    """As in the grading sandbox: the library's five raise; with all five given the run still works."""
    given = {k: _copy(f) for k, f in REFERENCES.items()}

    def withheld(*args, **kwargs):
        raise RuntimeError("withheld")

    for f in REFERENCES.values():
        monkeypatch.setattr(f, "__code__", withheld.__code__)
    with pytest.raises(RuntimeError):
        ne.run_experiment(SMALL, seed=1)
    result = ne.run_experiment(SMALL, seed=1, functions=given)
    ne.policy_latencies(result, n_starts=1)  # the result's own functions again
    assert result.latencies.shape == (4,)


def test_a_broken_student_function_changes_the_run():
    def ring_without_wrap(weights, activity, action, delta, alpha, width):
        factor = np.exp(-((np.arange(weights.shape[0]) - action) ** 2) / (2 * width**2))  # index distance
        return weights + alpha * delta * factor[:, None] * activity[None, :]

    config = ne.NavigationConfig(
        n_trials=4, exploration_steps=60, max_trial_steps=40, n_wavelengths=2, n_orientations=4, width=20.0
    )
    default = ne.run_experiment(config, seed=1)
    broken = ne.run_experiment(config, seed=1, functions={"ring_update": ring_without_wrap})
    assert not np.allclose(broken.action_cells.weights, default.action_cells.weights)
    never = ne.run_experiment(SMALL, seed=1, functions={"should_recruit": lambda a, t, m: False})
    assert never.n_cells == 0


def test_unknown_function_names_are_refused():
    with pytest.raises(ValueError, match="unknown"):
        ne.run_experiment(SMALL, functions={"gabor_kernels": ng.gabor_kernel})
