"""Hidden checks of ex4 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

import numpy as np

from rlcourse.dqn.core import double_dqn_targets, dqn_targets, linear_epsilon
from rlcourse.grading.checks import check, expect, expect_array, expect_close, public_checks

_public = public_checks()  # the public module's helpers
TORCH_TOL, loss_case, probe, reference = _public.TORCH_TOL, _public.loss_case, _public.probe, _public.reference


@check("q1", "a long run: len, overwriting, uniform sampling, other obs_dim")
def hidden_buffer_long(student):
    lengths, sample = _public._trace(student, capacity=50, n_push=333, sample_size=5000, seed=7, obs_dim=3)
    expect_array(lengths, np.minimum(np.arange(1, 334), 50), call="len after each of 333 pushes, capacity 50")
    k = _public._which(sample, 5000, obs_dim=3)
    expect(
        set(k.tolist()) == set(range(283, 333)),
        f"samples should be transitions 283-332, got {k.min()}-{k.max()} ({len(set(k.tolist()))} distinct)",
        call="capacity 50, 333 pushes, sample(5000)",
    )
    counts = np.bincount(k - 283, minlength=50)
    expect(
        counts.min() >= 50 and counts.max() <= 160,
        f"5000 uniform samples of 50 transitions should give each "
        f"about 100 times; counts range {counts.min()}-{counts.max()}",
        call="capacity 50, sample(5000)",
    )


@check("q1", "the buffer fills exactly to capacity, then wraps around")
def hidden_buffer_wrap(student):
    for n_push, expected in ((7, range(0, 7)), (8, range(1, 8)), (14, range(7, 14))):
        _, sample = _public._trace(student, capacity=7, n_push=n_push, sample_size=700, seed=1, obs_dim=2)
        k = set(_public._which(sample, 700, obs_dim=2).tolist())
        expect(
            k == set(expected),
            f"expected transitions {min(expected)}-{max(expected)}, got {sorted(k)}",
            call=f"capacity 7, {n_push} pushes, sample(700)",
        )


@check("q1", "a large buffer, partly filled: only what was pushed")
def hidden_buffer_partial(student):
    _, sample = _public._trace(student, capacity=50, n_push=10, sample_size=1000, seed=2)
    k = set(_public._which(sample, 1000).tolist())
    expect(
        k == set(range(10)), f"expected transitions 0-9, got {sorted(k)}", call="capacity 50, 10 pushes, sample(1000)"
    )


@check("q2", "random batches, several gammas, numpy-like shapes")
def hidden_targets_random(student):
    rng = np.random.default_rng(140)
    for gamma in (0.0, 0.5, 0.99, 1.0):
        r, q = rng.normal(size=9), rng.normal(size=(9, 2)) * 10
        done = (rng.random(9) < 0.3).astype(float)
        expect_array(
            _public._tensors(student, "dqn_targets", r, q, done, gamma),
            dqn_targets(r, q, done, gamma),
            call=f"9 transitions, 2 actions, gamma {gamma}",
        )


@check("q2", "one action only")
def hidden_targets_one_action(student):
    r, q, done = np.array([1.0, -2.0, 0.5]), np.array([[3.0], [4.0], [5.0]]), np.array([0.0, 0.0, 1.0])
    expect_array(
        _public._tensors(student, "dqn_targets", r, q, done, 0.9),
        dqn_targets(r, q, done, 0.9),
        call="3 transitions, next_q_target of shape (3, 1)",
    )


@check("q3", "the online max is not the target max; random batches")
def hidden_double_random(student):
    rng = np.random.default_rng(150)
    for gamma in (0.5, 0.99):
        r, online, target = rng.normal(size=10), rng.normal(size=(10, 5)), rng.normal(size=(10, 5))
        online[:, 0] += 5.0  # the online network always prefers action 0, the target network usually not
        done = (np.arange(10) % 4 == 0).astype(float)
        expect_array(
            _public._tensors(student, "double_dqn_targets", r, online, target, done, gamma),
            double_dqn_targets(r, online, target, done, gamma),
            call=f"10 transitions, 5 actions, gamma {gamma}, online argmax always action 0",
        )


@check("q4", "no target network (target_net is q_net): still the semi-gradient", weight=2)
def hidden_loss_shared(student):
    case = loss_case(160, n=12, gamma=0.95, n_terminal=3)
    _public.expect_online_grads(
        probe(student, case, shared=True), reference(case, shared=True), "target_net is q_net, 12 transitions"
    )


@check("q4", "bigger batch, more actions, all terminated and none terminated")
def hidden_loss_cases(student):
    for seed, n_terminal in ((161, 0), (162, 32)):
        case = loss_case(seed, n=32, n_actions=3, gamma=0.99, n_terminal=n_terminal)
        got, want = probe(student, case), reference(case)
        expect_close(got["value"], want["value"], call=f"32 transitions, {n_terminal} terminated", **TORCH_TOL)
        _public.expect_online_grads(got, want, f"32 transitions, {n_terminal} terminated")
        expect(
            not _public.touches_target(got),
            "the target network received gradients",
            call=f"32 transitions, {n_terminal} terminated",
        )


@check("q5", "other schedules: increasing, zero-length start, fractional steps")
def hidden_epsilon_other(student):
    cases = [
        (0, 0.1, 0.5, 10),
        (5, 0.1, 0.5, 10),
        (10, 0.1, 0.5, 10),
        (11, 0.1, 0.5, 10),
        (3, 0.3, 0.3, 4),
        (7999, 1.0, 0.04, 8000),
        (8000, 1.0, 0.04, 8000),
        (50_000, 1.0, 0.04, 8000),
    ]
    for args in cases:
        expect_close(student.linear_epsilon(*args), linear_epsilon(*args), call=f"linear_epsilon{args}")
