"""Apprenticeship learning by matching feature expectations (Abbeel & Ng 2004) on a deterministic tabular MDP.

The MDP is ``next_state[s, a]`` (S, A) with a state reward r(s) = w·φ(s), ``features`` φ (S, k). A policy's
feature expectations μ(π) = E[Σ_{t<T} γ^t φ(s_t) | π, s_0 ~ p0] make its value linear in w: V(π) = w·μ(π).
If ||μ(π) − μ_E|| ≤ ε and ||w*||₂ ≤ 1, then |V(π) − V(π_E)| ≤ ε whatever the expert's unknown reward w*.
The terrain grid's expert reward (defined here, the thesis gives none): ``EXPERT_WEIGHTS``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from rlcourse.apprenticeship.terrain import PUNISHMENT, grid_transitions, random_terrain, terrain_features

# w* on (pavement, sand, forest, water, debris, goal): the thesis's punishments, a goal worth 10, ||w*||₂ = 1
EXPERT_WEIGHTS = np.append(-PUNISHMENT, 10.0) / np.linalg.norm(np.append(-PUNISHMENT, 10.0))
METHODS = ("projection", "max-margin")


def check_mdp(next_state: np.ndarray, features: np.ndarray | None = None) -> tuple[int, int]:
    """(S, A) of a valid transition table (and matching features), or a ValueError saying what is wrong."""
    next_state = np.asarray(next_state)
    if next_state.ndim != 2 or not np.issubdtype(next_state.dtype, np.integer):
        raise ValueError(f"next_state must be an int array (S, A); got {next_state.dtype} of shape {next_state.shape}")
    n_states = next_state.shape[0]
    if next_state.min() < 0 or next_state.max() >= n_states:
        raise ValueError(f"next_state entries must be state indices in 0..{n_states - 1}")
    if features is not None and (np.ndim(features) != 2 or len(features) != n_states):
        raise ValueError(f"features must have shape (S, k) = ({n_states}, k); got {np.shape(features)}")
    return next_state.shape


def check_trajectories(trajectories: np.ndarray, n_states: int) -> np.ndarray:
    """Demonstrations as an int array (m, T) of states, or a ValueError saying what is wrong."""
    trajectories = np.asarray(trajectories)
    if trajectories.ndim != 2 or trajectories.shape[1] < 1 or not np.issubdtype(trajectories.dtype, np.integer):
        raise ValueError(
            "demonstrations must be an int array (m trajectories, T steps) of state indices; got "
            f"{trajectories.dtype} of shape {trajectories.shape} (stack equal-length trajectories)"
        )
    if trajectories.min() < 0 or trajectories.max() >= n_states:
        raise ValueError(f"demonstrations hold states outside 0..{n_states - 1}")
    return trajectories


@nb.njit(cache=True)
def _bellman_sweeps(next_state, reward, gamma, threshold, max_iter, v):
    """In-place (Gauss–Seidel) sweeps of V(s) ← r(s) + γ max_a V(next(s, a)); the number done, or −1."""
    for sweep in range(max_iter):
        delta = 0.0
        for s in range(len(v) - 1, -1, -1):  # from the last state (the grid's goal) back: values flow fast
            best = -np.inf
            for a in range(next_state.shape[1]):
                best = max(best, v[next_state[s, a]])
            value = reward[s] + gamma * best
            delta = max(delta, abs(value - v[s]))
            v[s] = value
        if delta <= threshold:
            return sweep + 1
    return -1


def value_iteration(
    next_state: np.ndarray, reward: np.ndarray, gamma: float, tol: float = 1e-10, max_iter: int = 1_000_000
) -> tuple[np.ndarray, np.ndarray]:
    """V and Q of the optimal policy for the state reward r(s), by iterating the Bellman optimality operator

        Q(s, a) = r(s) + γ V(next(s, a)),   V(s) = max_a Q(s, a),

    until a sweep changes V by at most tol·(1 − γ) (then V is within tol of V*). Returns V (S,), Q (S, A).
    """
    n_states, _ = check_mdp(next_state)
    reward = np.asarray(reward, dtype=float)
    if reward.shape != (n_states,):
        raise ValueError(f"reward must have shape (S,) = ({n_states},); got {reward.shape}")
    if not 0 <= gamma < 1:
        raise ValueError(f"gamma must be in [0, 1) for an infinite horizon; got {gamma}")
    v = np.zeros(n_states)
    if (
        _bellman_sweeps(np.asarray(next_state, dtype=np.int64), reward, float(gamma), tol * (1 - gamma), max_iter, v)
        < 0
    ):
        raise RuntimeError(f"value iteration did not converge in {max_iter} sweeps")
    return v, reward[:, None] + gamma * v[next_state]


def _successors(next_state: np.ndarray, policy: np.ndarray) -> np.ndarray:
    """next(s, π(s)) for every state s under the deterministic ``policy`` (S,)."""
    return next_state[np.arange(len(next_state)), policy]


def discounted_visitation(
    next_state: np.ndarray, policy: np.ndarray, start: np.ndarray, gamma: float, horizon: int
) -> np.ndarray:
    """d(s) = Σ_{t<T} γ^t P(s_t = s) under the deterministic ``policy`` (S,) from s_0 ~ ``start`` (S,)."""
    n_states, _ = check_mdp(next_state)
    successor = _successors(next_state, policy)
    p, d = np.asarray(start, dtype=float), np.zeros(n_states)
    for t in range(horizon):
        d += gamma**t * p
        p = np.bincount(successor, weights=p, minlength=n_states)
    return d


def policy_feature_expectations(
    next_state: np.ndarray, policy: np.ndarray, features: np.ndarray, start: np.ndarray, gamma: float, horizon: int
) -> np.ndarray:
    """μ(π) = E[Σ_{t<T} γ^t φ(s_t)] = Σ_s d(s) φ(s), exactly (no sampling), shape (k,)."""
    check_mdp(next_state, features)
    return discounted_visitation(next_state, policy, start, gamma, horizon) @ features


def demonstrations(next_state: np.ndarray, policy: np.ndarray, starts: np.ndarray, horizon: int) -> np.ndarray:
    """The states (m, T) of the deterministic ``policy`` from each of the m ``starts``."""
    n_states, _ = check_mdp(next_state)
    successor = _successors(next_state, policy)
    states = [np.asarray(starts, dtype=np.int64)]
    for _ in range(horizon - 1):
        states.append(successor[states[-1]])
    return np.stack(states, axis=1)


def feature_expectations(trajectories: np.ndarray, features: np.ndarray, gamma: float) -> np.ndarray:
    """The expert's empirical feature expectations μ̂_E = (1/m) Σ_i Σ_t γ^t φ(s_t^(i)), shape (k,)."""
    features = np.asarray(features, dtype=float)
    if features.ndim != 2:
        raise ValueError(f"features must have shape (S, k); got {features.shape}")
    trajectories = check_trajectories(trajectories, len(features))
    discount = gamma ** np.arange(trajectories.shape[1])
    return np.einsum("t,mtk->k", discount, features[trajectories]) / len(trajectories)


def start_distribution(trajectories: np.ndarray, n_states: int) -> np.ndarray:
    """p0(s): the demonstrations' empirical distribution of first states, shape (S,)."""
    trajectories = check_trajectories(trajectories, n_states)
    return np.bincount(trajectories[:, 0], minlength=n_states) / len(trajectories)


def projection_step(mu_bar: np.ndarray, mu: np.ndarray, mu_expert: np.ndarray) -> np.ndarray:
    """Abbeel & Ng's projection: the point of the segment [μ̄, μ] (the line, in their eq.) closest to μ_E,

    μ̄' = μ̄ + [(μ − μ̄)·(μ_E − μ̄) / (μ − μ̄)·(μ − μ̄)] (μ − μ̄).
    """
    step = np.asarray(mu, dtype=float) - mu_bar
    squared = float(step @ step)
    if squared == 0.0:  # the new policy brings nothing new: μ̄ stays
        return np.asarray(mu_bar, dtype=float)
    return mu_bar + float(step @ (mu_expert - mu_bar)) / squared * step


def min_norm_point(points: np.ndarray, target: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """λ on the simplex minimising ||target − Σ_j λ_j points_j||₂: the convex hull's point nearest to target.

    Wolfe's (1976) exact active-set method on the shifted points p_j − target: the affine minimum-norm point of
    a support set is found by a small linear solve; a negative weight shrinks the support, a point below the
    current one's supporting plane enlarges it. Returns λ, shape (n,).
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or len(points) == 0 or points.shape[1] != np.shape(target)[0]:
        raise ValueError(
            f"points must have shape (n >= 1, k) with k = len(target) = {np.shape(target)[0]}; got {points.shape}"
        )
    p = points - target
    scale = max(1.0, float(np.max(np.abs(p))) ** 2)
    support = [int(np.argmin(np.einsum("ij,ij->i", p, p)))]
    weights = np.array([1.0])
    for _ in range(10 * len(points) + 10):
        x = weights @ p[support]
        j = int(np.argmin(p @ x))
        if p[j] @ x >= x @ x - tol * scale or j in support:  # no point below the plane through x: optimal
            break
        support, weights = support + [j], np.append(weights, 0.0)
        while True:  # minor cycle: move to the affine minimiser of the support, dropping points that go negative
            gram = p[support] @ p[support].T
            system = np.block([[gram, np.ones((len(support), 1))], [np.ones((1, len(support))), np.zeros((1, 1))]])
            alpha = np.linalg.lstsq(system, np.append(np.zeros(len(support)), 1.0), rcond=None)[0][:-1]
            if np.all(alpha > tol):
                weights = alpha
                break
            shrinking = alpha <= tol
            theta = np.min(weights[shrinking] / (weights[shrinking] - alpha[shrinking]))
            weights = weights + theta * (alpha - weights)
            keep = weights > tol
            support, weights = [s for s, k in zip(support, keep) if k], weights[keep] / weights[keep].sum()
    lam = np.zeros(len(points))
    lam[support] = weights
    return lam


def max_margin_step(mus: np.ndarray, mu_expert: np.ndarray) -> tuple[np.ndarray, float]:
    """Abbeel & Ng's max-margin QP  max_{t, ||w||₂ ≤ 1} t  s.t.  w·μ_E ≥ w·μ^(j) + t  for all j.

    Its dual is the distance from μ_E to the convex hull of the μ^(j) (an SVM with one point on one side),
    so w = (μ_E − μ̃)/t and t = ||μ_E − μ̃||₂ with μ̃ = Σ λ_j μ^(j) from :func:`min_norm_point`. Returns (w, t).
    """
    nearest = min_norm_point(mus, mu_expert) @ np.asarray(mus, dtype=float)
    gap = np.asarray(mu_expert, dtype=float) - nearest
    t = float(np.linalg.norm(gap))
    return (gap / t if t > 0 else gap), t


_reference_feature_expectations = feature_expectations  # apprenticeship_learning's parameters shadow the names
_reference_projection_step = projection_step


def _feature_vector(value, k: int) -> np.ndarray:
    """A replacement piece's answer as a finite float vector (k,), or a ValueError saying what came back."""
    vector = np.asarray(value, dtype=float)
    if vector.shape != (k,) or not np.all(np.isfinite(vector)):
        raise ValueError(
            f"expected a finite feature vector of shape ({k},), got {vector.dtype} of shape {vector.shape}"
        )
    return vector


@dataclass
class ApprenticeshipResult:
    method: str
    policies: list[np.ndarray]  # π^(0), π^(1), ... (deterministic, shape (S,))
    mus: np.ndarray  # μ^(j), shape (n, k)
    weights: list[np.ndarray] = field(default_factory=list)  # w^(i) (unit norm), one per iteration
    margins: list[float] = field(default_factory=list)  # t^(i) = ||μ_E − μ̄^(i−1)|| (or the QP's margin)
    mixture: np.ndarray | None = None  # λ of the selected mixture of the π^(j) (selection step)

    @property
    def best_iterate(self) -> int:
        """The single π^(j) with the largest mixture weight (the iterate nearest the selected mixture)."""
        return int(np.argmax(self.mixture))


def apprenticeship_learning(
    next_state: np.ndarray,
    features: np.ndarray,
    trajectories: np.ndarray,
    gamma: float,
    method: str = "projection",
    epsilon: float = 1e-3,
    max_iter: int = 100,
    seed: int = 0,
    *,
    feature_expectations: Callable[[np.ndarray, np.ndarray, float], np.ndarray] | None = None,
    projection_step: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> ApprenticeshipResult:
    """Abbeel & Ng (2004), §3: find policies whose feature expectations come within ε of the expert's.

    π^(0) is a random policy (from ``seed``). Iteration i: w^(i) = μ_E − μ̄^(i−1) (projection) or the max-margin
    QP's w (``max_margin_step``), t^(i) = its margin; stop if t^(i) ≤ ε; else π^(i) = optimal policy for
    r = w^(i)·φ (value iteration), μ^(i) = μ(π^(i)). The learner's μ uses the demonstrations' start distribution
    and horizon, so μ_E is reachable exactly. Selection: the mixture λ of the π^(j) nearest to μ_E.

    ``feature_expectations`` and ``projection_step`` replace the library's pieces (ex8 q5 passes a student's, called
    over the wire). A given ``feature_expectations`` also computes each μ^(j): from the paths of the deterministic
    π^(j) out of the demonstrations' start states, over their horizon, which is exactly μ(π^(j)).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    n_states, n_actions = check_mdp(next_state, features)
    trajectories = check_trajectories(trajectories, n_states)
    start, horizon = start_distribution(trajectories, n_states), trajectories.shape[1]
    project = _reference_projection_step if projection_step is None else projection_step
    if feature_expectations is None:
        mu_expert = _reference_feature_expectations(trajectories, features, gamma)

        def mu_of(policy: np.ndarray) -> np.ndarray:
            return policy_feature_expectations(next_state, policy, features, start, gamma, horizon)

    else:
        mu_expert = _feature_vector(feature_expectations(trajectories, features, gamma), features.shape[1])

        def mu_of(policy: np.ndarray) -> np.ndarray:
            paths = demonstrations(next_state, policy, trajectories[:, 0], horizon)
            return _feature_vector(feature_expectations(paths, features, gamma), features.shape[1])

    policies = [np.random.default_rng(seed).integers(n_actions, size=n_states)]
    result = ApprenticeshipResult(method, policies, mu_of(policies[0])[None])
    mu_bar = result.mus[0]
    for i in range(max_iter):
        if method == "projection":
            mu_bar = (
                result.mus[0] if i == 0 else _feature_vector(project(mu_bar, result.mus[-1], mu_expert), len(mu_bar))
            )
            w, t = mu_expert - mu_bar, float(np.linalg.norm(mu_expert - mu_bar))
            w = w / t if t > 0 else w
        else:
            w, t = max_margin_step(result.mus, mu_expert)
        result.margins.append(t)
        if t <= epsilon:
            break
        result.weights.append(w)
        policies.append(np.argmax(value_iteration(next_state, features @ w, gamma)[1], axis=1))
        result.mus = np.vstack([result.mus, mu_of(policies[-1])])
    result.mixture = min_norm_point(result.mus, mu_expert)
    return result


def policy_agreement(policy: np.ndarray, q_expert: np.ndarray, states: np.ndarray, rtol: float = 1e-9) -> float:
    """Share of ``states`` where the policy's action is one of the expert's optimal ones (ties count: the
    terrain's integer punishments make equally good routes common): Q_E(s, π(s)) ≥ max_a Q_E(s, a) − tol."""
    states = np.asarray(states)
    best = q_expert[states].max(axis=1)
    tol = rtol * max(1.0, float(np.max(np.abs(q_expert))))
    return float(np.mean(q_expert[states, np.asarray(policy)[states]] >= best - tol))


@dataclass
class ExpertProblem:
    terrain: np.ndarray  # (N, N) terrain indices
    next_state: np.ndarray  # (S, 4)
    features: np.ndarray  # φ, (S, 6)
    q_expert: np.ndarray  # the expert's optimal Q for w* = EXPERT_WEIGHTS, (S, 4)
    demos: np.ndarray  # its demonstrations, (m, T) states


def terrain_expert(
    size: int, gamma: float = 0.99, n_demos: int = 50, horizon: int = 1000, seed: int = 0
) -> ExpertProblem:
    """An IRL problem: the map ``random_terrain(size, seed)``, an expert optimal for r = w*·φ (γ), and its
    ``n_demos`` demonstrations of ``horizon`` states from uniformly random cells (drawn with ``seed``)."""
    terr = random_terrain(size, seed)
    next_state, phi = grid_transitions(size), terrain_features(terr)
    q = value_iteration(next_state, phi @ EXPERT_WEIGHTS, gamma)[1]
    starts = np.random.default_rng(seed).integers(size * size, size=n_demos)
    return ExpertProblem(terr, next_state, phi, q, demonstrations(next_state, np.argmax(q, axis=1), starts, horizon))
