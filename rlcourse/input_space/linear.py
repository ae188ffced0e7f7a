"""Linear Q-values on features and semi-gradient SARSA, one step at a time and SARSA(λ) across runs.

    Q(s, a | w) = Σ_j w_aj φ_j(s)
    E(w)        = ½ [r + γ SG{Q(s', a' | w)} − Q(s, a | w)]²          (SG: stop-gradient on the target)
    −∂E/∂w_a    = δ φ(s),   δ = r + γ Q(s', a') − Q(s, a)             (δ = r − Q(s, a) at a terminal step)

so one semi-gradient SARSA(0) step is w_a ← w_a + α δ φ(s) for the action a that was taken, and
nothing else changes. :func:`q_values` and :func:`sarsa_update` are the references of the exercise ex1 (q2,
q4; its q3, ε-greedy, is :func:`rlcourse.policies.epsilon_greedy`). :class:`SarsaLambda` is the same rule with eligibility
traces, vectorised over R independent runs (weights of shape (R, n_actions, J)).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from rlcourse.policies import batch_epsilon_greedy

TraceKind = Literal["accumulating", "replacing"]


def q_values(weights: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Q(s, a) = Σ_j w_aj φ_j(s) for every action.

    Args:
        weights: w, shape (n_actions, J).
        phi: φ(s), shape (J,) for one state or (N, J) for a batch.

    Returns:
        shape (n_actions,) for one state, (N, n_actions) for a batch.
    """
    return np.asarray(phi) @ np.asarray(weights).T


def sarsa_update(
    weights: np.ndarray,
    phi: np.ndarray,
    action: int,
    reward: float,
    phi_next: np.ndarray,
    action_next: int,
    terminated: bool,
    alpha: float,
    gamma: float,
) -> np.ndarray:
    """One semi-gradient SARSA(0) step: w_a ← w_a + α δ φ(s) (only the row of the action taken).

    δ = r + γ Q(s', a') − Q(s, a), or δ = r − Q(s, a) when s' is terminal (a terminal state has
    value 0, so there is nothing to bootstrap from; ``phi_next`` and ``action_next`` are then unused).

    Returns:
        new weights, shape (n_actions, J); the input array is not modified.
    """
    weights = np.asarray(weights, dtype=float)
    q_sa = weights[action] @ phi
    target = reward if terminated else reward + gamma * (weights[action_next] @ phi_next)
    new_weights = weights.copy()
    new_weights[action] += alpha * (target - q_sa) * np.asarray(phi)
    return new_weights


@dataclass
class SarsaLambda:
    """Semi-gradient SARSA(λ) with eligibility traces, for R independent runs at once.

    Per run, per step (S&B §12.7):  δ = r + γ Q(s', a') − Q(s, a)   (δ = r − Q(s, a) if s' terminal)
        z ← γλ z;   z_a ← z_a + φ(s)       (accumulating)   or   z_a ← max(z_a, φ(s))   (replacing)
        w ← w + α δ z;                       z ← 0 after a terminal step.
    The update of one run never touches another run's weights. Weights start at ``init`` (Q = 0 is
    the standard choice; with reward −1 per step it is optimistic, which drives exploration).
    """

    n_runs: int
    n_actions: int
    n_features: int
    alpha: float
    gamma: float = 1.0
    lam: float = 0.9
    trace: TraceKind = "replacing"
    init: float = 0.0
    weights: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        shape = (self.n_runs, self.n_actions, self.n_features)
        self.weights = np.full(shape, float(self.init))
        # Traces are stored as z = scale[r] · ẑ: the decay z ← γλ z then costs one multiply per run
        # instead of a pass over (R, A, J). ẑ is rescaled long before ``scale`` could underflow.
        self._z = np.zeros(shape)
        self._scale = np.ones(self.n_runs)
        self._buffer = np.empty(shape)
        self._runs = np.arange(self.n_runs)

    @property
    def traces(self) -> np.ndarray:
        """The eligibility traces z, shape (R, n_actions, J)."""
        return self._scale[:, None, None] * self._z

    def q_values(self, phi: np.ndarray, runs: np.ndarray | None = None) -> np.ndarray:
        """Q(s_r, ·) for each run r: phi (R, J) → (R, n_actions); or only for the indices ``runs``."""
        weights = self.weights if runs is None else self.weights[runs]
        return np.einsum("raj,rj->ra", weights, phi)

    def act(
        self, phi: np.ndarray, epsilon: float, rng: np.random.Generator, runs: np.ndarray | None = None
    ) -> np.ndarray:
        """ε-greedy actions (R,) on each run's own Q (or for the indices ``runs``, phi of shape (len(runs), J))."""
        return batch_epsilon_greedy(self.q_values(phi, runs), epsilon, rng)

    def update(
        self,
        phi: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        phi_next: np.ndarray,
        action_next: np.ndarray,
        terminated: np.ndarray,
        active: np.ndarray | None = None,
        q_next: np.ndarray | None = None,
    ) -> np.ndarray:
        """One SARSA(λ) step in every run (in place, for speed); returns the TD errors δ (R,).

        Runs with ``active`` False (e.g. finished their episodes) keep their weights (δ = 0).
        ``q_next`` = Q(s', a') (R,) with the current weights, if the caller has it already (from acting).
        """
        r = self._runs
        q_sa = np.einsum("rj,rj->r", self.weights[r, action], phi)
        if q_next is None:
            q_next = np.einsum("rj,rj->r", self.weights[r, action_next], phi_next)
        delta = reward + np.where(terminated, 0.0, self.gamma * q_next) - q_sa
        if active is not None and not active.all():
            delta = np.where(active, delta, 0.0)
        self._decay_traces(self.gamma * self.lam)
        phi_hat = phi * (1.0 / self._scale)[:, None]  # φ in the units of ẑ
        if self.trace == "accumulating":
            self._z[r, action] += phi_hat
        else:
            self._z[r, action] = np.maximum(self._z[r, action], phi_hat)
        np.multiply(self._z, (self.alpha * delta * self._scale)[:, None, None], out=self._buffer)
        self.weights += self._buffer  # w ← w + α δ z
        if np.any(terminated):
            self.reset_traces(terminated)
        return delta

    def _decay_traces(self, factor: float) -> None:
        if factor == 0.0:
            self._z[:] = 0.0
            self._scale[:] = 1.0
            return
        self._scale *= factor
        small = self._scale < 1e-100
        if small.any():
            self._z[small] *= self._scale[small, None, None]
            self._scale[small] = 1.0

    def reset_traces(self, runs: np.ndarray) -> None:
        """Clear the traces of the given runs (boolean mask or indices), e.g. at a time-out."""
        self._z[runs] = 0.0
        self._scale[runs] = 1.0
