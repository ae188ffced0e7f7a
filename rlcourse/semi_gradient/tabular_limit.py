"""The tabular limit: with sharp, non-overlapping RBFs the semi-gradient is SARSA, the full gradient is not.

Lecture 3, part 2, "Theorem: semi-gradient versus full gradient". States s_i = i on a chain,
Gaussian features φ_j(s) = exp(−½ ((s − s_j)/σ)²) centred on the states themselves. As σ → 0,
φ(s_i) → e_i (one-hot), so Q(s_i, a | w) = w_ai: the weights ARE the Q-table. Then

* a semi-gradient step, w_a ← w_a + α δ φ(s), changes exactly one entry, Q(s,a) += α δ — tabular SARSA;
* a full-gradient step also moves the target: w_a' ← w_a' − α γ δ φ(s'), so Q(s',a') −= α γ δ as well.
  The gap to SARSA is α γ |δ| and does not shrink with σ. Seen through the row of the action taken,
  w_a (the update one writes down for ∂E/∂w_aj), the extra term γ δ φ_j(s') appears only if a = a'.

:func:`tabular_limit_gaps` measures max |Q_after(FA update) − Q_after(tabular SARSA)| over random
transitions for a range of widths, starting each time from the same Q-table the features induce.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rlcourse.input_space.features import rbf_features
from rlcourse.input_space.linear import q_values
from rlcourse.semi_gradient.gradients import full_gradient, semi_gradient

GradientFn = Callable[..., np.ndarray]  # (weights, phi, action, reward, phi_next, action_next, terminated, gamma)


def chain_features(n_states: int, width: float) -> np.ndarray:
    """Φ[i, j] = φ_j(s_i) = exp(−½((i − j)/σ)²) on the chain s_i = i: shape (n_states, n_states).

    ``width`` σ is in units of the spacing between states; Φ → I as σ → 0.
    """
    positions = np.arange(n_states, dtype=float)[:, None]
    return rbf_features(positions, positions, np.array([width]))


def tabular_sarsa_update(
    q_table: np.ndarray,
    state: int,
    action: int,
    reward: float,
    state_next: int,
    action_next: int,
    terminated: bool,
    alpha: float,
    gamma: float,
) -> np.ndarray:
    """Tabular SARSA: Q(s,a) ← Q(s,a) + α [r + γ Q(s',a') − Q(s,a)] (no bootstrap at a terminal step).

    ``q_table`` has shape (n_actions, n_states); returns a new table.
    """
    target = reward if terminated else reward + gamma * q_table[action_next, state_next]
    new = np.array(q_table, dtype=float)
    new[action, state] += alpha * (target - q_table[action, state])
    return new


@dataclass(frozen=True)
class Transitions:
    """A batch of transitions (s, a, r, s', a', terminated) on the chain, each array of shape (T,)."""

    state: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    state_next: np.ndarray
    action_next: np.ndarray
    terminated: np.ndarray

    def __len__(self) -> int:
        return len(self.state)


def random_transitions(
    n_transitions: int, n_states: int, n_actions: int, rng: np.random.Generator, p_terminal: float = 0.0
) -> Transitions:
    """Random chain transitions: s uniform, s' ∈ {s−1, s, s+1} (clipped), a, a' uniform, r ~ N(0, 1)."""
    state = rng.integers(n_states, size=n_transitions)
    state_next = np.clip(state + rng.integers(-1, 2, size=n_transitions), 0, n_states - 1)
    return Transitions(
        state=state,
        action=rng.integers(n_actions, size=n_transitions),
        reward=rng.standard_normal(n_transitions),
        state_next=state_next,
        action_next=rng.integers(n_actions, size=n_transitions),
        terminated=rng.random(n_transitions) < p_terminal,
    )


def update_gaps(
    weights: np.ndarray,
    features: np.ndarray,
    transitions: Transitions,
    alpha: float,
    gamma: float,
    semi_gradient_fn: GradientFn = semi_gradient,
    full_gradient_fn: GradientFn = full_gradient,
) -> dict[str, np.ndarray]:
    """Per transition: how far one FA step moves the Q-table away from one tabular SARSA step.

    Both start from the table Q = W Φᵀ the features induce. Returns arrays of shape (T,):
    ``semi``/``full`` — max over the whole table of |Q_FA − Q_SARSA|; ``semi_row``/``full_row`` — the
    same restricted to row a (the values of the action taken). The gradient functions are pluggable
    (same signature as :func:`rlcourse.semi_gradient.gradients.semi_gradient`), e.g. a student's.
    """
    q_before = q_values(weights, features).T  # (n_actions, n_states)
    gaps = {key: np.empty(len(transitions)) for key in ("semi", "full", "semi_row", "full_row")}
    for t in range(len(transitions)):
        s, a, s2, a2 = (
            int(v[t]) for v in (transitions.state, transitions.action, transitions.state_next, transitions.action_next)
        )
        r, done = float(transitions.reward[t]), bool(transitions.terminated[t])
        q_sarsa = tabular_sarsa_update(q_before, s, a, r, s2, a2, done, alpha, gamma)
        for name, gradient in (("semi", semi_gradient_fn), ("full", full_gradient_fn)):
            grad = gradient(weights, features[s], a, r, features[s2], a2, done, gamma)
            diff = np.abs(q_values(weights - alpha * grad, features).T - q_sarsa)
            gaps[name][t] = diff.max()
            gaps[f"{name}_row"][t] = diff[a].max()
    return gaps


@dataclass(frozen=True)
class TabularLimit:
    """Gap to tabular SARSA versus RBF width (each a max over the random transitions), shape (n_widths,).

    ``full_row_same``/``full_row_other``: the full-gradient gap in row a for transitions with a = a' /
    a ≠ a'. ``full_limit`` = α γ max|δ| over the non-terminal transitions: the full gradient's gap at σ → 0.
    """

    widths: np.ndarray
    semi: np.ndarray
    full: np.ndarray
    semi_row: np.ndarray
    full_row_same: np.ndarray
    full_row_other: np.ndarray
    full_limit: float


def tabular_limit_gaps(
    widths: np.ndarray | None = None,
    n_states: int = 10,
    n_actions: int = 2,
    n_transitions: int = 200,
    alpha: float = 0.5,
    gamma: float = 0.9,
    p_terminal: float = 0.1,
    seed: int = 0,
    semi_gradient_fn: GradientFn = semi_gradient,
    full_gradient_fn: GradientFn = full_gradient,
) -> TabularLimit:
    """Gap between the FA update and tabular SARSA as the RBF width σ shrinks (default 2 → 0.1 spacings).

    The same random weights W ~ N(0, 1) and transitions are used at every width; the gradient
    functions are pluggable as in :func:`update_gaps`.
    """
    widths = np.geomspace(2.0, 0.1, 25) if widths is None else np.asarray(widths, dtype=float)
    rng = np.random.default_rng(seed)
    weights = rng.standard_normal((n_actions, n_states))
    transitions = random_transitions(n_transitions, n_states, n_actions, rng, p_terminal)
    same = transitions.action == transitions.action_next
    per_width = [
        update_gaps(weights, chain_features(n_states, w), transitions, alpha, gamma, semi_gradient_fn, full_gradient_fn)
        for w in widths
    ]

    # the limit σ → 0: Φ = I, W is the table, δ is the tabular TD error
    live = ~transitions.terminated
    delta = (
        transitions.reward
        + gamma * weights[transitions.action_next, transitions.state_next]
        - weights[transitions.action, transitions.state]
    )
    return TabularLimit(
        widths=widths,
        semi=np.array([g["semi"].max() for g in per_width]),
        full=np.array([g["full"].max() for g in per_width]),
        semi_row=np.array([g["semi_row"].max() for g in per_width]),
        full_row_same=np.array([g["full_row"][same].max(initial=0.0) for g in per_width]),
        full_row_other=np.array([g["full_row"][~same].max(initial=0.0) for g in per_width]),
        full_limit=float(alpha * gamma * np.abs(delta[live]).max(initial=0.0)),
    )
