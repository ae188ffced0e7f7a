"""Maximum-entropy IRL (Ziebart et al. 2008) on a deterministic tabular MDP, finite horizon T, undiscounted.

Paths are exponentially more likely the more reward they collect: P(ζ | θ) ∝ exp(θ·f_ζ), f_ζ = Σ_t φ(s_t)
(thesis eqs. 3.7–3.9). The mean log-likelihood of the demonstrations L(θ) is concave with gradient

    ∇L(θ) = f̃ − Σ_t Σ_s D_t(s) φ(s)          (eq. 3.12: expert feature counts − expected ones),

D_t the expected state visitation frequencies of the MaxEnt policy from the demonstrations' start states.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rlcourse.apprenticeship.irl import check_mdp, check_trajectories, start_distribution


def _logsumexp(q: np.ndarray) -> np.ndarray:
    top = q.max(axis=1)
    return top + np.log(np.exp(q - top[:, None]).sum(axis=1))


def soft_value_iteration(next_state: np.ndarray, reward: np.ndarray, horizon: int) -> np.ndarray:
    """The MaxEnt policy π_t(a|s) = exp(Q_t(s, a) − V_t(s)), shape (T − 1, S, A), from the backward pass

    V_{T−1}(s) = r(s),   Q_t(s, a) = r(s) + V_{t+1}(next(s, a)),   V_t(s) = log Σ_a exp Q_t(s, a).
    """
    check_mdp(next_state)
    if horizon < 2:
        raise ValueError(f"horizon must be >= 2 (a trajectory of T states has T − 1 actions); got {horizon}")
    v = np.asarray(reward, dtype=float)
    policies = np.empty((horizon - 1, *next_state.shape))
    for t in range(horizon - 2, -1, -1):
        q = reward[:, None] + v[next_state]
        v = _logsumexp(q)
        policies[t] = np.exp(q - v[:, None])
    return policies


def state_visitation(next_state: np.ndarray, policies: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Expected state visitation frequencies D_t(s), shape (T, S), by the forward pass

    D_0 = p0,   D_{t+1}(s') = Σ_{s, a} D_t(s) π_t(a|s) [next(s, a) = s'].
    """
    n_states, _ = check_mdp(next_state)
    visits = [np.asarray(start, dtype=float)]
    for policy in policies:
        visits.append(
            np.bincount(next_state.ravel(), weights=(visits[-1][:, None] * policy).ravel(), minlength=n_states)
        )
    return np.stack(visits)


_reference_soft_value_iteration = soft_value_iteration  # the hooks' parameters shadow the names
_reference_state_visitation = state_visitation


def _check(next_state, features, trajectories, theta):
    n_states, _ = check_mdp(next_state, features)
    trajectories = check_trajectories(trajectories, n_states)
    if trajectories.shape[1] < 2:
        raise ValueError("MaxEnt IRL needs demonstrations of at least 2 states (T >= 2)")
    if np.shape(theta) != (np.shape(features)[1],):
        raise ValueError(f"theta must have shape (k,) = ({np.shape(features)[1]},); got {np.shape(theta)}")
    return trajectories


def _passes(soft_value_iteration, state_visitation):
    """The backward and forward passes: the library's, or the replacements given (ex8 q6 passes a student's)."""
    return (
        _reference_soft_value_iteration if soft_value_iteration is None else soft_value_iteration,
        _reference_state_visitation if state_visitation is None else state_visitation,
    )


def _checked(value, shape: tuple[int, ...], what: str) -> np.ndarray:
    """A replacement pass's answer as a finite float array of ``shape``, or a ValueError saying what came back."""
    array = np.asarray(value, dtype=float)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise ValueError(
            f"expected {what} as finite numbers of shape {shape}, got {array.dtype} of shape {array.shape}"
        )
    return array


def maxent_gradient(
    theta: np.ndarray,
    next_state: np.ndarray,
    features: np.ndarray,
    trajectories: np.ndarray,
    *,
    soft_value_iteration: Callable | None = None,
    state_visitation: Callable | None = None,
) -> np.ndarray:
    """∇L(θ) = f̃ − Σ_t D_t·φ, with f̃ = (1/m) Σ_i Σ_t φ(s_t^(i)) the expert's mean feature counts, shape (k,).

    ``soft_value_iteration`` and ``state_visitation`` replace the library's passes (same signatures)."""
    trajectories = _check(next_state, features, trajectories, theta)
    backward, forward = _passes(soft_value_iteration, state_visitation)
    horizon, shape = trajectories.shape[1], np.shape(next_state)
    policies = _checked(backward(next_state, features @ theta, horizon), (horizon - 1, *shape), "policies")
    visits = forward(next_state, policies, start_distribution(trajectories, len(features)))
    visits = _checked(visits, (horizon, shape[0]), "visitation frequencies")
    return features[trajectories].sum(axis=1).mean(axis=0) - visits.sum(axis=0) @ features


def log_likelihood(theta: np.ndarray, next_state: np.ndarray, features: np.ndarray, trajectories: np.ndarray) -> float:
    """L(θ) = (1/m) Σ_i Σ_t log P(s_{t+1} | s_t) with P(s'|s) = Σ_{a: next(s, a) = s'} π_t(a|s) (moves that
    lead to the same cell, e.g. two bumps into a corner, are one observed transition)."""
    trajectories = _check(next_state, features, trajectories, theta)
    policies = soft_value_iteration(next_state, features @ theta, trajectories.shape[1])
    s, s_next = trajectories[:, :-1], trajectories[:, 1:]
    t = np.arange(trajectories.shape[1] - 1)
    leads = next_state[s] == s_next[..., None]  # (m, T − 1, A): which actions make the observed move
    if not leads.any(axis=-1).all():
        raise ValueError("demonstrations hold a move the transition table does not allow")
    return float(np.log((policies[t, s] * leads).sum(axis=-1)).sum(axis=1).mean())


@dataclass
class MaxEntResult:
    theta: np.ndarray  # recovered reward weights θ, shape (k,)
    gradient_norms: list[float]  # ||∇L|| per iteration
    policy: np.ndarray  # the recovered behaviour: argmax_a π_0(a|s), shape (S,)


def maxent_irl(
    next_state: np.ndarray,
    features: np.ndarray,
    trajectories: np.ndarray,
    learning_rate: float = 0.05,
    n_iter: int = 300,
    tol: float = 1e-6,
    *,
    soft_value_iteration: Callable | None = None,
    state_visitation: Callable | None = None,
) -> MaxEntResult:
    """Gradient ascent θ ← θ + η ∇L(θ) / T (counts grow with the horizon T) from θ = 0, until ||∇L|| ≤ tol·T.

    ``soft_value_iteration`` and ``state_visitation`` replace the library's passes (ex8 q6 passes a student's,
    called over the wire: the loop, the gradient and the recovered policy's argmax run in the caller's process)."""
    trajectories = _check(next_state, features, trajectories, np.zeros(np.shape(features)[1]))
    horizon = trajectories.shape[1]
    passes = dict(soft_value_iteration=soft_value_iteration, state_visitation=state_visitation)
    theta, norms = np.zeros(features.shape[1]), []
    for _ in range(n_iter):
        gradient = maxent_gradient(theta, next_state, features, trajectories, **passes)
        norms.append(float(np.linalg.norm(gradient)))
        if norms[-1] <= tol * horizon:
            break
        theta = theta + learning_rate * gradient / horizon
    backward, _ = _passes(soft_value_iteration, state_visitation)
    policies = _checked(
        backward(next_state, features @ theta, horizon), (horizon - 1, *np.shape(next_state)), "policies"
    )
    return MaxEntResult(theta, norms, np.argmax(policies[0], axis=1))
