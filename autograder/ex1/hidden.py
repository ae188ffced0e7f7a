"""Hidden checks of ex1 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

import numpy as np

from rlcourse.grading.checks import check, expect, expect_array
from rlcourse.grading.harness_ex1 import sampled_actions
from rlcourse.input_space.features import rbf_features
from rlcourse.input_space.linear import q_values, sarsa_update


def _random_problem(seed, d, n_states, n_centers):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(n_states, d)), rng.normal(size=(n_centers, d)), rng.uniform(0.2, 3.0, size=d))


@check("q1", "random states in three dimensions")
def rbf_3d(student):
    states, centers, widths = _random_problem(100, 3, 6, 7)
    expect_array(
        student.rbf_features(states, centers, widths),
        rbf_features(states, centers, widths),
        call="6 random states in 3-D, 7 centres",
    )


@check("q1", "a state on a centre")
def rbf_on_centre(student):
    states, centers, widths = _random_problem(101, 2, 1, 4)
    expect_array(
        student.rbf_features(centers[2], centers, widths),
        rbf_features(centers[2], centers, widths),
        call="the state equal to centre 2",
        hint="phi_j(c_j) = 1",
    )


@check("q2", "random weights, several actions")
def q_random(student):
    rng = np.random.default_rng(102)
    weights, phi = rng.normal(size=(4, 9)), rng.uniform(size=(5, 9))
    expect_array(student.q_values(weights, phi), q_values(weights, phi), call="weights (4, 9), phi (5, 9)")
    expect_array(student.q_values(weights, phi[0]), q_values(weights, phi[0]), call="weights (4, 9), phi (9,)")


@check("q3", "epsilon = 1 is uniform")
def eps_uniform(student):
    acts = sampled_actions(student, [9.0, 0.0, 0.0, 0.0, 0.0], 1.0, 5000, 105)
    freq = np.bincount(acts, minlength=5) / len(acts)
    expect(
        np.all(np.abs(freq - 0.2) < 0.03),
        f"expected each action with frequency 0.2, got {freq.round(3).tolist()}",
        call="q=[9, 0, 0, 0, 0], epsilon=1",
    )


@check("q4", "random transitions, the same action twice")
def sarsa_random(student):
    rng = np.random.default_rng(106)
    for trial in range(6):
        weights = rng.normal(size=(3, 6))
        phi, phi_next = rng.uniform(size=(2, 6))
        a = int(rng.integers(3))
        a_next = a if trial % 2 == 0 else int(rng.integers(3))
        args = (weights, phi, a, float(rng.normal()), phi_next, a_next, bool(trial == 5), 0.3, 0.95)
        expect_array(
            student.sarsa_update(*args),
            sarsa_update(*args),
            call=f"random transition {trial} (a={a}, a'={a_next}, terminated={trial == 5})",
        )
