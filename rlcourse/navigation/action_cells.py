"""Action cells: 120 movement directions on a ring, reading the view cells, Q(s,a) = Σ_j w_j(a) φ_j.

Neighbouring directions should learn similar things, so when action a* learns at rate α, every
action a learns at rate α·G(a, a*), with a Gaussian in the distance ON THE RING (0 and 119 are
neighbours):

    d(a, a*) = min(|a − a*|, n − |a − a*|),   G(a, a*) = exp(−d² / 2·width²)   (width 0: only a*),
    w_j(a) ← w_j(a) + α δ G(a, a*) φ_j.

With eligibility traces the same factor goes into the trace, e_j(a) ← γλ e_j(a) + G(a, a*) φ_j,
and every step w ← w + α δ e, where δ = r + γ Q(s', a') − Q(s, a) (SARSA) or r + γ max_a Q(s', a) −
Q(s, a) (Watkins' Q(λ): traces are cut after an exploratory action).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rlcourse.policies import epsilon_greedy, softmax_action

N_ACTIONS = 120


def ring_distance(a: np.ndarray | int, b: np.ndarray | int, n: int = N_ACTIONS) -> np.ndarray:
    """Distance on a ring of n actions: min(|a − b| mod n, n − |a − b| mod n)."""
    diff = np.abs(np.asarray(a) - np.asarray(b)) % n
    return np.minimum(diff, n - diff)


def ring_factor(action: int, n_actions: int = N_ACTIONS, width: float = 0.0, neighbours: float = 1.0) -> np.ndarray:
    """G(a, action) = κ exp(−d(a, action)² / 2 width²) for every a ≠ action, G(action, action) = 1 (n_actions,).

    κ = ``neighbours`` ≤ 1 is the neighbours' reduced rate; width 0 gives a one-hot vector.
    """
    d = ring_distance(np.arange(n_actions), action, n_actions).astype(float)
    if width <= 0:
        return (d == 0).astype(float)
    return np.where(d == 0, 1.0, neighbours * np.exp(-(d**2) / (2 * width**2)))


def ring_update(
    weights: np.ndarray, activity: np.ndarray, action: int, delta: float, alpha: float, width: float
) -> np.ndarray:
    """New weights (n_actions, n_cells): w(a) + α δ G(a, action) φ for every action a on the ring."""
    weights = np.asarray(weights, dtype=float)
    factor = ring_factor(action, weights.shape[0], width)
    return weights + alpha * delta * factor[:, None] * np.asarray(activity, dtype=float)[None, :]


class ActionCells:
    """A ring of action cells with weights w_j(a) to a growing view-cell population, and eligibility traces.

    ``method``: "sarsa" or "q" (Watkins' Q(λ)); ``width``: ring generalisation (0 switches it off);
    ``policy``: "epsilon" (ε-greedy, ``epsilon``) or "softmax" (inverse temperature ``beta``).
    ``neighbours``: κ, the neighbours' rate relative to the winner's. ``trace``: "accumulating",
    e ← γλ e + G φ, or "replacing", e ← max(γλ e, G φ). ``update``: a function with the signature of
    :func:`ring_update` that spreads each step over the ring (a student's function, ex6); it gives the
    step G φ = ring_update(0, φ, a, 1, κ, width) + (1 − κ) φ at a.
    """

    def __init__(
        self,
        n_actions: int = N_ACTIONS,
        alpha: float = 0.1,
        gamma: float = 0.95,
        lam: float = 0.9,
        width: float = 5.0,
        method: str = "sarsa",
        policy: str = "epsilon",
        epsilon: float = 0.1,
        beta: float = 50.0,
        update: Callable | None = None,
        neighbours: float = 1.0,
        trace: str = "accumulating",
    ):
        if method not in ("sarsa", "q") or policy not in ("epsilon", "softmax"):
            raise ValueError("method is 'sarsa' or 'q'; policy is 'epsilon' or 'softmax'")
        if trace not in ("accumulating", "replacing"):
            raise ValueError("trace is 'accumulating' or 'replacing'")
        self.n_actions, self.alpha, self.gamma, self.lam, self.width = n_actions, alpha, gamma, lam, width
        self.method, self.policy, self.epsilon, self.beta = method, policy, epsilon, beta
        self.update, self.neighbours, self.trace = update, neighbours, trace
        self.weights = np.zeros((n_actions, 0))
        self.traces = np.zeros((n_actions, 0))

    def grow(self, n_cells: int) -> None:
        """Give newly recruited view cells zero weights and traces."""
        n_cells = max(n_cells, self.weights.shape[1])
        if self.weights.shape[1] < n_cells:
            self.weights = np.pad(self.weights, ((0, 0), (0, n_cells - self.weights.shape[1])))
        if self.traces.shape[1] < n_cells:
            self.traces = np.pad(self.traces, ((0, 0), (0, n_cells - self.traces.shape[1])))

    def q_values(self, phi: np.ndarray) -> np.ndarray:
        """Q(s, a) = Σ_j w_j(a) φ_j for all a."""
        self.grow(len(phi))
        return self.weights @ phi

    def act(self, phi: np.ndarray, rng: np.random.Generator) -> int:
        q = self.q_values(phi)
        if self.policy == "softmax":
            return softmax_action(q, self.beta, rng)
        return epsilon_greedy(q, self.epsilon, rng)

    def reset_traces(self) -> None:
        self.traces[:] = 0.0

    def learn(
        self, phi: np.ndarray, action: int, reward: float, phi_next: np.ndarray | None, next_action: int | None
    ) -> float:
        """One TD(λ) step from (φ, a, r, φ', a'); ``phi_next`` None marks a terminal transition. Returns δ."""
        self.grow(len(phi) if phi_next is None else len(phi_next))
        phi = np.pad(phi, (0, self.weights.shape[1] - len(phi)))
        target = reward
        greedy_next = True
        if phi_next is not None:
            q_next = self.weights @ phi_next
            if self.method == "sarsa":
                target += self.gamma * q_next[next_action]
            else:
                target += self.gamma * q_next.max()
                greedy_next = bool(q_next[next_action] == q_next.max())
        delta = target - self.weights[action] @ phi
        self.traces *= self.gamma * self.lam
        if self.update is not None:  # κ G + (1 − κ) at the winner: the given update at rate κ, the rest by hand
            kappa = self.neighbours if self.width > 0 else 1.0
            step = np.array(self.update(np.zeros_like(self.traces), phi, action, 1.0, kappa, self.width), dtype=float)
            step[action] += (1.0 - kappa) * phi
        else:
            step = ring_factor(action, self.n_actions, self.width, self.neighbours)[:, None] * phi[None, :]
        if self.trace == "replacing":  # e ← max(γλ e, G φ): repeated similar steps do not pile up
            np.maximum(self.traces, step, out=self.traces)
        else:
            self.traces += step
        self.weights += self.alpha * delta * self.traces
        if phi_next is None or (self.method == "q" and not greedy_next):
            self.reset_traces()
        return float(delta)
