"""The A-split and A-presplit examples (Sutton & Barto, 2nd ed., Example 11.2 and §11.6), and runners.

A-split (γ = 1, tabular features, one action): every episode starts in A, moves with reward 0 to B
or C with probability ½ each, and terminates from B with reward 1, from C with reward 0. True values
v(A) = ½, v(B) = 1, v(C) = 0.

* semi-gradient TD(0) converges to the true values;
* the full ("naive residual") gradient descends E[δ²] and converges to v(B) = ¾, v(C) = ¼ (v(A) = ½):
  from A the sampled δ is v(B) − v(A) or v(C) − v(A), and squaring before averaging pulls v(B) down and
  v(C) up towards v(A). The culprit is the stochastic transition: the gradient of E[δ²] is not the
  gradient of (E[δ])².

A-presplit: the split happens before the episode starts — two start states A1 → B (then reward 1) and
A2 → C (then reward 0), each with probability ½, everything else deterministic.

* ``aliased=False``: A1 and A2 have their own features. The system is deterministic, δ can be 0 on
  every transition, and both gradients reach the true values v(A1) = 1, v(A2) = 0, v(B) = 1, v(C) = 0.
* ``aliased=True`` (Sutton & Barto's version): A1 and A2 look the same (one shared observation A),
  so the learner sees exactly the data of A-split. Semi-gradient TD gets v(B) = 1, v(C) = 0 and the
  best shared v(A) = ½; the full gradient again finds v(B) = ¾, v(C) = ¼ — as S&B §11.6 note, even the
  double-sampling residual-gradient algorithm does, since here it equals the naive one.

The environments are :class:`~rlcourse.semi_gradient.finite_mdp.FiniteMDPEnv` s (A-split's and Baird's kind).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

from rlcourse.semi_gradient.finite_mdp import FiniteMDPEnv, linear_mrp
from rlcourse.semi_gradient.gradients import GRADIENTS_V, GradientKind, fixed_point

GAMMA = 1.0


def _one_hot_features(n_obs: int, terminal_obs: Sequence[int]) -> np.ndarray:
    """Tabular features: one-hot for every non-terminal observation, a zero row for terminal ones."""
    live = [o for o in range(n_obs) if o not in terminal_obs]
    x = np.zeros((n_obs, len(live)))
    x[live, np.arange(len(live))] = 1.0
    return x


class ASplitEnv(FiniteMDPEnv):
    """Sutton & Barto Example 11.2. States/observations A=0, B=1, C=2, terminal T=3; one action (0)."""

    def __init__(self):
        p = np.zeros((1, 4, 4))
        p[0, 0, 1] = p[0, 0, 2] = 0.5  # A → B or C
        p[0, 1, 3] = p[0, 2, 3] = p[0, 3, 3] = 1.0
        r = np.zeros((1, 4, 4))
        r[0, 1, 3] = 1.0  # B → T pays 1
        super().__init__(
            p,
            r,
            start=[1, 0, 0, 0],
            terminal=[False, False, False, True],
            observation_of_state=[0, 1, 2, 3],
            features=_one_hot_features(4, [3]),
            state_names=["A", "B", "C", "T"],
        )


class APresplitEnv(FiniteMDPEnv):
    """A-presplit: start in A1 or A2 (½ each); A1 → B → T (reward 1 at the end), A2 → C → T (reward 0).

    ``aliased=True`` (S&B): observations A=0 (for both A1 and A2), B=1, C=2, T=3 — the same as A-split.
    ``aliased=False``: observations A1=0, A2=1, B=2, C=3, T=4.
    """

    def __init__(self, aliased: bool = True):
        p = np.zeros((1, 5, 5))
        p[0, 0, 2] = p[0, 1, 3] = 1.0  # A1 → B, A2 → C
        p[0, 2, 4] = p[0, 3, 4] = p[0, 4, 4] = 1.0
        r = np.zeros((1, 5, 5))
        r[0, 2, 4] = 1.0
        obs = [0, 0, 1, 2, 3] if aliased else [0, 1, 2, 3, 4]
        n_obs = max(obs) + 1
        self.aliased = aliased
        super().__init__(
            p,
            r,
            start=[0.5, 0.5, 0, 0, 0],
            terminal=[False] * 4 + [True],
            observation_of_state=obs,
            features=_one_hot_features(n_obs, [n_obs - 1]),
            state_names=["A1", "A2", "B", "C", "T"],
        )


def run_td(
    env: gym.Env,
    gradient: GradientKind | Callable[..., np.ndarray] = "semi",
    episodes: int = 5000,
    alpha: float = 0.02,
    gamma: float = GAMMA,
    seed: int = 0,
    w0: np.ndarray | None = None,
) -> np.ndarray:
    """Sample-based TD(0) on an episodic MRP (action 0): w ← w − α ∂E/∂w after every transition.

    ``gradient`` is ``"semi"`` (TD(0)), ``"full"`` (naive residual gradient) or a function with the
    signature of :func:`rlcourse.semi_gradient.gradients.semi_gradient_v` (e.g. a student's). The features are the
    environment's, ``env.unwrapped.features[obs]``.

    Returns:
        the weights after every episode, shape (episodes + 1, J); row 0 is ``w0`` (default 0).
    """
    grad_fn = gradient if callable(gradient) else GRADIENTS_V[gradient]
    x = env.unwrapped.features
    w = np.zeros(x.shape[1]) if w0 is None else np.array(w0, dtype=float)
    trajectory = np.empty((episodes + 1, len(w)))
    trajectory[0] = w
    obs, _ = env.reset(seed=seed)
    for episode in range(episodes):
        done = False
        while not done:
            obs_next, reward, terminated, truncated, _ = env.step(0)
            w = w - alpha * grad_fn(w, x[obs], reward, x[obs_next], terminated, gamma)
            obs, done = obs_next, terminated or truncated
        trajectory[episode + 1] = w
        obs, _ = env.reset()
    return trajectory


def tail_average(trajectory: np.ndarray, fraction: float = 0.5) -> np.ndarray:
    """Polyak average of the last ``fraction`` of a trajectory: the fixed point that constant-α noise hides."""
    return trajectory[int(len(trajectory) * (1 - fraction)) :].mean(axis=0)


def fixed_points(env: FiniteMDPEnv, gamma: float = GAMMA) -> dict[str, np.ndarray]:
    """Exact fixed points of the expected semi, full and double-sampling (Bellman) gradients, per feature."""
    mrp = linear_mrp(env, gamma)
    return {kind: fixed_point(mrp, kind) for kind in ("semi", "full", "bellman")}
