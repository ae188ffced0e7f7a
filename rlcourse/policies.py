"""Action choice from Q-values, shared by every part of the course: greedy, ε-greedy (with an action mask, for
one state or a batch of runs) and softmax.

    greedy:      a ∈ argmax_{a available} Q(s, a), ties broken uniformly at random
    ε-greedy:    with probability ε a uniformly random available action, else greedy
    softmax:     P(a) ∝ exp(β Q(s, a))

Ties are broken at random because with Q = 0 at the start every action is greedy: always taking the first one
would be a systematic bias, not exploration. A single greedy action draws nothing from the generator, so runs
without ties use one draw per choice (the streams of ex1's learning check depend on it).
:func:`epsilon_greedy` and :func:`batch_epsilon_greedy` are answers of ex1 q3 (withheld from the student library).
DQN (rlcourse.dqn.train) keeps its own two-line choice: ex4's students train with it before they have done ex1.
"""

from __future__ import annotations

import numpy as np


def greedy(q: np.ndarray, rng: np.random.Generator, mask: np.ndarray | None = None) -> int:
    """argmax_a q[a] over the available actions (``mask`` > 0; all when None), ties broken uniformly at random."""
    q = np.asarray(q)
    if mask is not None:
        q = np.where(np.asarray(mask) > 0, q, -np.inf)
    best = np.flatnonzero(q == q.max())
    return int(best[0]) if len(best) == 1 else int(rng.choice(best))


def epsilon_greedy(q: np.ndarray, epsilon: float, rng: np.random.Generator, mask: np.ndarray | None = None) -> int:
    """With probability ε a uniformly random available action, else :func:`greedy` (one ``rng.random()`` first)."""
    q = np.asarray(q)
    if rng.random() < epsilon:
        return int(rng.integers(len(q))) if mask is None else int(rng.choice(np.flatnonzero(np.asarray(mask) > 0)))
    return greedy(q, rng, mask)


def batch_epsilon_greedy(q: np.ndarray, epsilon: float, rng: np.random.Generator) -> np.ndarray:
    """:func:`epsilon_greedy` for R runs at once: q (R, n_actions) → actions (R,), ties broken at random.

    A random key in [0, 1) added only to the tied maxima picks one of them uniformly.
    """
    n_runs, n_actions = q.shape
    is_max = q == q.max(axis=1, keepdims=True)
    best = np.argmax(is_max + rng.random(q.shape) * is_max, axis=1)
    if epsilon <= 0:
        return best
    explore = rng.random(n_runs) < epsilon
    return np.where(explore, rng.integers(n_actions, size=n_runs), best)


def softmax_action(q: np.ndarray, beta: float, rng: np.random.Generator) -> int:
    """An action drawn with probability ∝ exp(β Q(s, a)) (shifted by max Q so that exp cannot overflow)."""
    z = beta * (np.asarray(q) - np.max(q))
    p = np.exp(z)
    return int(rng.choice(len(p), p=p / p.sum()))
