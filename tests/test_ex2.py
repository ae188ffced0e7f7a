"""ex2's grading harnesses (rlcourse.grading.harness_ex2 in the checker, the raw-output probes of
rlcourse.grading.probes), run here with the library references in place of a student, through the wire's encoding.

`rlcourse validate ex2` (the lead's suite) covers solution, stub and mistakes; these tests pin the harnesses
themselves to known values: the references must come out exactly as the library computes them.
"""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.grading import harness_ex2 as harness
from rlcourse.grading import probes
from rlcourse.grading.checks import CheckFailed
from rlcourse.grading.harness_ex1 import LocalStudent
from rlcourse.semi_gradient.asplit import ASplitEnv, run_td, tail_average
from rlcourse.semi_gradient.gradients import (
    full_gradient,
    full_gradient_loss,
    full_gradient_v,
    semi_gradient,
    semi_gradient_loss,
    semi_gradient_v,
    td_error,
)
from rlcourse.semi_gradient.tabular_limit import tabular_limit_gaps


def _transitions(seed: int, n: int = 12):
    rng = np.random.default_rng(seed)
    for k in range(n):
        a = int(rng.integers(3))
        yield (
            rng.normal(size=(3, 5)),
            rng.random(5),
            a,
            float(rng.normal()),
            rng.random(5),
            a if k % 2 else int(rng.integers(3)),
            bool(k % 5 == 4),
            0.9,
        )


@pytest.mark.parametrize("q_gradient, v_gradient", [(semi_gradient, semi_gradient_v), (full_gradient, full_gradient_v)])
def test_state_value_gradient_is_the_linear_v_gradient(q_gradient, v_gradient):
    grad_v = probes.state_value_gradient(q_gradient)
    for w, x, _, r, x_next, _, done, gamma in _transitions(0):
        np.testing.assert_allclose(
            grad_v(w[0], x, r, x_next, done, gamma), v_gradient(w[0], x, r, x_next, done, gamma), atol=1e-12
        )


def test_state_value_gradient_rejects_a_wrong_shape():
    with pytest.raises(ValueError, match=r"must have shape \(1, 3\)"):
        probes.state_value_gradient(lambda w, *args: np.zeros(3))(np.zeros(3), np.ones(3), 0.0, np.ones(3), False, 1.0)


def _student(**functions):
    return LocalStudent(functions)


def test_loss_gradients_with_and_without_stop_gradient():
    for args in _transitions(1):
        semi = harness.loss_gradients(_student(semi_gradient_loss=semi_gradient_loss), *args)
        full = harness.loss_gradients(_student(semi_gradient_loss=full_gradient_loss), *args)
        np.testing.assert_allclose(semi["autograd"], semi_gradient(*args), atol=1e-12)
        np.testing.assert_allclose(full["autograd"], full_gradient(*args), atol=1e-12)
        # the value is the same loss, so "without StopGradient" is the full gradient for both
        for got in (semi, full):
            np.testing.assert_allclose(got["without_stop_gradient"], full_gradient(*args), atol=1e-9)
            assert got["value"] == pytest.approx(0.5 * td_error(*args) ** 2, rel=1e-12)


def test_the_loss_probe_returns_raw_values_only():
    args = next(_transitions(4))
    got = probes.loss_gradients(semi_gradient_loss, *args, points=[(0.0, 0.0), (1.0, 2.0)])
    assert set(got) == {"value", "autograd", "at"}
    r, gamma, done = args[3], args[7], args[6]
    expected = [0.5 * (r + (0.0 if done else gamma * qb) - qa) ** 2 for qa, qb in [(0.0, 0.0), (1.0, 2.0)]]
    np.testing.assert_allclose(got["at"], expected, rtol=1e-12)


def test_loss_gradients_of_a_constant_loss_are_zero_and_a_non_tensor_is_refused():
    import torch

    args = next(_transitions(2))
    got = harness.loss_gradients(_student(semi_gradient_loss=lambda q_sa, q_next, r, g, t: torch.tensor(1.0)), *args)
    assert got["value"] == 1.0 and not got["autograd"].any() and not got["without_stop_gradient"].any()
    with pytest.raises(TypeError, match="must return a torch tensor with one element"):
        probes.loss_gradients(lambda q_sa, q_next, r, g, t: 1.0, *args)


def test_batch_loss_gradient_is_the_mean_semi_gradient():
    rng = np.random.default_rng(3)
    n = 7
    w, phi, phi_next = rng.normal(size=(3, 4)), rng.random((n, 4)), rng.random((n, 4))
    a, a_next, r, done = rng.integers(3, size=n), rng.integers(3, size=n), rng.normal(size=n), np.arange(n) % 3 == 0
    got = harness.batch_loss_gradient(
        _student(semi_gradient_loss=semi_gradient_loss), w, phi, a, r, phi_next, a_next, done, 0.8
    )
    per = [semi_gradient(w, phi[i], a[i], r[i], phi_next[i], a_next[i], done[i], 0.8) for i in range(n)]
    np.testing.assert_allclose(got["autograd"], np.mean(per, axis=0), atol=1e-12)


REFERENCES = dict(semi_gradient=semi_gradient, full_gradient=full_gradient)


def test_asplit_expected_values_are_sutton_and_barto_fixed_points():
    got = harness.asplit_expected(_student(**REFERENCES))
    np.testing.assert_allclose(got["semi_gradient"], [0.5, 1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(got["full_gradient"], [0.5, 0.75, 0.25], atol=1e-9)
    presplit = harness.asplit_expected(_student(**REFERENCES), presplit=True)
    for name in REFERENCES:  # A-presplit, tabular: deterministic, both exact
        np.testing.assert_allclose(presplit[name], [1, 0, 1, 0], atol=1e-9)


def test_asplit_sampled_values_within_the_exercise_tolerance_and_as_the_library_runs_them():
    got = harness.asplit_sampled(_student(**REFERENCES))
    np.testing.assert_allclose(got["semi_gradient"][1:], [1.0, 0.0], atol=0.02)
    np.testing.assert_allclose(got["full_gradient"][1:], [0.75, 0.25], atol=0.02)
    short = harness.asplit_sampled(_student(**REFERENCES), episodes=300, alpha=0.02, seed=3)
    for name, kind in (("semi_gradient", "semi"), ("full_gradient", "full")):  # stepped together = run alone
        library = tail_average(run_td(ASplitEnv(), kind, episodes=300, alpha=0.02, seed=3))
        np.testing.assert_allclose(short[name], library, atol=1e-12)


def test_tabular_limit_computed_here_is_the_librarys():
    got = harness.tabular_limit(_student(**REFERENCES), n_transitions=30, seed=0)
    ref = tabular_limit_gaps(n_transitions=30, seed=0)
    for field in ("semi", "full", "semi_row", "full_row_same", "full_row_other"):
        np.testing.assert_array_equal(getattr(got, field), getattr(ref, field))
    assert got.semi[-1] <= 1e-9 and got.full_limit > 0 and got.full[-1] == pytest.approx(got.full_limit)


def test_a_gradient_of_the_wrong_shape_fails_the_check():
    wrong = _student(semi_gradient=lambda w, *args: np.zeros(3), full_gradient=full_gradient)
    with pytest.raises(CheckFailed, match=r"semi_gradient returned, for weights of shape \(2, 10\).*got shape \(3,\)"):
        harness.tabular_limit(wrong, n_transitions=5)
    with pytest.raises(CheckFailed, match="expected a real array of shape"):
        harness.asplit_expected(_student(semi_gradient=lambda *args: None), ("semi_gradient",), sweeps=1)
