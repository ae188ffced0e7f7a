"""ex2's checks, the checker's side: the student's gradients come over the wire raw; every number that decides
points (the tabular limit's gaps, A-split's values, the loss's derivatives) is computed here.

* :func:`gradients` — the student's ``semi_gradient`` or ``full_gradient`` on many transitions in one request
  (``probes.call_chain``), each value checked to be a real array of the weights' shape.
* :func:`tabular_limit` — q5: :func:`rlcourse.semi_gradient.tabular_limit.tabular_limit_gaps` run here, its gradient calls
  answered by the student's functions (one request for all of them: every step starts from the same weights).
* :func:`asplit_sampled` / :func:`asplit_expected` — q6: sampled TD(0) (as :func:`rlcourse.semi_gradient.asplit.run_td`, the
  environment and its random stream here, one request per transition) and noise-free expected updates (one
  request per sweep) on A-split or the tabular A-presplit, the student's gradients as linear-V gradients,
  the semi and the full one stepped together.
* :func:`loss_gradients` — q4: the raw outputs of the student's torch loss (its value, autograd's gradient,
  which cannot cross the wire as a graph, and its value at four points near the transition's Q-values), from
  which the gradient "without StopGradient" is taken here by central differences.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rlcourse.grading import probes
from rlcourse.grading.checks import CheckFailed
from rlcourse.grading.wire import student_ref
from rlcourse.input_space.mountain_car import real_array
from rlcourse.semi_gradient import tabular_limit as tl
from rlcourse.semi_gradient.asplit import GAMMA, APresplitEnv, ASplitEnv, tail_average
from rlcourse.semi_gradient.finite_mdp import linear_mrp


def _real_array(value, shape: tuple, what: str) -> np.ndarray:
    return real_array(value, shape, what, error=CheckFailed)


def gradients(student, requests: list, common: list = ()) -> list[np.ndarray]:
    """The student's gradient functions on ``requests`` ``[(name, args), ...]`` in one request; each value a
    real array of the shape of its ``weights`` (the first argument, or ``common[j]`` for ``chain_common(j)``),
    else the check fails."""
    values = student.run(
        "rlcourse.grading.probes:call_chain", [[student_ref(name), list(args)] for name, args in requests], list(common)
    )
    if not isinstance(values, list) or len(values) != len(requests):
        raise CheckFailed(f"{len(requests)} calls came back as {type(values).__name__} values")
    found = []
    for (name, args), value in zip(requests, values):
        weights = args[0]
        if isinstance(weights, dict) and "__common__" in weights:
            weights = common[weights["__common__"]]
        found.append(
            _real_array(value, np.shape(weights), f"{name} returned, for weights of shape {np.shape(weights)}, a value")
        )
    return found


# ---------------------------------------------------------------- q5 the tabular limit


def tabular_limit(student, **kwargs) -> tl.TabularLimit:
    """:func:`rlcourse.semi_gradient.tabular_limit.tabular_limit_gaps` (same keyword arguments) with the student's
    ``semi_gradient`` and ``full_gradient``, computed in this process.

    The library function runs twice: once to record the transitions it asks the gradients about, then, after
    one request for all of them, with the student's answers in the same order."""
    asked: list = []

    def recorder(name: str) -> Callable:
        def gradient(*args):
            asked.append((name, args))
            return np.zeros(np.shape(args[0]))

        return gradient

    tl.tabular_limit_gaps(
        semi_gradient_fn=recorder("semi_gradient"), full_gradient_fn=recorder("full_gradient"), **kwargs
    )
    weights = asked[0][1][0]  # every step starts from the same weights: sent once
    requests = [(name, (probes.chain_common(0), *args[1:]) if args[0] is weights else args) for name, args in asked]
    answers = iter(zip(asked, gradients(student, requests, [weights])))

    def answerer(name: str) -> Callable:
        def gradient(*args):
            (asked_name, _), value = next(answers)
            assert asked_name == name, "tabular_limit_gaps asked in another order the second time"
            return value

        return gradient

    return tl.tabular_limit_gaps(
        semi_gradient_fn=answerer("semi_gradient"), full_gradient_fn=answerer("full_gradient"), **kwargs
    )


# ---------------------------------------------------------------- q6 A-split


def _env(presplit: bool):
    return APresplitEnv(aliased=False) if presplit else ASplitEnv()


def _v_args(w, x, reward, x_next, terminated, gamma) -> tuple:
    """The arguments of a linear-Q gradient for v(s | w) = w · x(s): weights (1, J) and a = a' = 0, as
    :func:`rlcourse.grading.probes.state_value_gradient` makes them in the notebook."""
    return (np.asarray(w, dtype=float)[None, :], x, 0, float(reward), x_next, 0, bool(terminated), float(gamma))


def asplit_sampled(
    student,
    names: tuple[str, ...] = ("semi_gradient", "full_gradient"),
    episodes: int = 5000,
    alpha: float = 0.02,
    seed: int = 0,
    presplit: bool = False,
) -> dict[str, np.ndarray]:
    """Sampled TD(0) from w = 0 with each of the student's gradients ``names``, as :func:`rlcourse.semi_gradient.asplit.run_td`
    runs it: name → the mean weights over the second half of the episodes.

    The runs see the same transitions (one environment, seeded ``seed``: the MRP's sampling does not depend on
    w), so they are stepped together, one request per transition for all of them."""
    env = _env(presplit)
    x = env.unwrapped.features
    weights = {name: np.zeros(x.shape[1]) for name in names}
    trajectory = {name: np.empty((episodes + 1, x.shape[1])) for name in names}
    for name in names:
        trajectory[name][0] = weights[name]
    obs, _ = env.reset(seed=seed)
    with np.errstate(all="ignore"):
        for episode in range(episodes):
            done = False
            while not done:
                obs_next, reward, terminated, truncated, _ = env.step(0)
                requests = [
                    (name, _v_args(weights[name], x[obs], reward, x[obs_next], terminated, GAMMA)) for name in names
                ]
                for name, grad in zip(names, gradients(student, requests)):
                    weights[name] = weights[name] - alpha * grad[0]
                obs, done = obs_next, terminated or truncated
            for name in names:
                trajectory[name][episode + 1] = weights[name]
            obs, _ = env.reset()
    return {name: tail_average(trajectory[name]) for name in names}


def asplit_expected(
    student,
    names: tuple[str, ...] = ("semi_gradient", "full_gradient"),
    sweeps: int = 300,
    alpha: float = 0.5,
    presplit: bool = False,
) -> dict[str, np.ndarray]:
    """Noise-free expected updates on A-split (or the tabular A-presplit) with each of the student's ``names``:

        w ← w − α Σ_s d(s) Σ_s' P(s, s') g(w; x(s), R(s, s'), x(s'), s' terminal)

    (d = expected visits per episode, :func:`rlcourse.semi_gradient.finite_mdp.linear_mrp`), one request per sweep for all of
    them; name → w after ``sweeps``."""
    env = _env(presplit)
    mrp = linear_mrp(env, GAMMA)
    x = mrp.features
    pairs = [
        (s, s2, mrp.weighting[s] * mrp.transitions[s, s2])
        for s in range(len(x))
        for s2 in range(len(x))
        if mrp.weighting[s] * mrp.transitions[s, s2] > 0
    ]
    weights = {name: np.zeros(x.shape[1]) for name in names}
    with np.errstate(all="ignore"):
        for _ in range(sweeps):
            requests = [
                (name, _v_args(weights[name], x[s], mrp.rewards[s, s2], x[s2], env.terminal[s2], GAMMA))
                for name in names
                for s, s2, _ in pairs
            ]
            grads = iter(gradients(student, requests))
            for name in names:
                weights[name] = weights[name] - alpha * sum(p * next(grads)[0] for _, _, p in pairs)
    return weights


# ---------------------------------------------------------------- q4 the torch loss

STEP = 1e-3  # of the central differences: exact up to rounding for a loss quadratic in the Q-values


def loss_gradients(student, weights, phi, action, reward, phi_next, action_next, terminated, gamma) -> dict:
    """The student's ``semi_gradient_loss`` on the linear model Q(s, a | w) = w_a · φ(s) of one transition.

    Returns ``value`` (the loss), ``autograd`` (∂loss/∂w by autograd: the semi-gradient if the target is
    stopped) and ``without_stop_gradient``: the gradient of the same loss with nothing stopped, by the chain rule
    ∂loss/∂Q(s,a) φ(s) in row a + ∂loss/∂Q(s',a') φ(s') in row a', the two partial derivatives of the loss's
    VALUE taken here by central differences from its values at (Q(s,a) ± h, Q(s',a')) and (Q(s,a), Q(s',a') ± h).
    """
    weights, phi, phi_next = (np.asarray(v, dtype=float) for v in (weights, phi, phi_next))
    qa, qb = float(weights[action] @ phi), float(weights[action_next] @ phi_next)
    points = [(qa + STEP, qb), (qa - STEP, qb), (qa, qb + STEP), (qa, qb - STEP)]
    got = student.run(
        "rlcourse.grading.probes:loss_gradients",
        student_ref("semi_gradient_loss"),
        weights,
        phi,
        action,
        reward,
        phi_next,
        action_next,
        terminated,
        gamma,
        points,
    )
    value, autograd, at = _loss_fields(got, weights.shape, len(points))
    d_sa, d_next = (at[0] - at[1]) / (2 * STEP), (at[2] - at[3]) / (2 * STEP)
    without = np.zeros(weights.shape)
    without[action] += d_sa * phi
    without[action_next] += d_next * phi_next
    return {"value": value, "autograd": autograd, "without_stop_gradient": without}


def batch_loss_gradient(student, weights, phi, action, reward, phi_next, action_next, terminated, gamma) -> dict:
    """The student's ``semi_gradient_loss`` on a batch of transitions (see ``probes.batch_loss_gradient``):
    ``value`` and ``autograd``, checked for their kind and shape."""
    got = student.run(
        "rlcourse.grading.probes:batch_loss_gradient",
        student_ref("semi_gradient_loss"),
        weights,
        phi,
        action,
        reward,
        phi_next,
        action_next,
        terminated,
        gamma,
    )
    value, autograd, _ = _loss_fields(got, np.shape(weights), 0)
    return {"value": value, "autograd": autograd}


def _loss_fields(got, shape: tuple, n_points: int) -> tuple[float, np.ndarray, np.ndarray]:
    if not isinstance(got, dict):
        raise CheckFailed(f"the loss probe returned {type(got).__name__}")
    value = got.get("value")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CheckFailed(f"semi_gradient_loss: expected a scalar loss, got {value!r:.80}")
    autograd = _real_array(got.get("autograd"), tuple(shape), "autograd's gradient of your loss in the weights")
    at = np.zeros(0)
    if n_points:
        at = _real_array(got.get("at"), (n_points,), "your loss at the points near the transition")
    return float(value), autograd, at
