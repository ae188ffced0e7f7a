"""Baird's counterexample (Sutton & Barto, 2nd ed., §11.2, Figs. 11.1-11.2): off-policy semi-gradient diverges.

Seven states, all rewards 0, γ = 0.99, so the true value function is v = 0 — and it is representable.
Linear features with 8 weights:  v(i) = 2 w_i + w_8  for the six upper states i = 1..6,
v(7) = w_7 + 2 w_8  for the lower state. Two actions: *dashed* jumps to one of the six upper states
uniformly, *solid* jumps to the lower state. The behaviour policy b takes dashed with probability 6/7
(so the next state is uniform over all seven), the target policy π always takes solid.

* semi-gradient off-policy TD(0):  w ← w + α ρ δ x(s),  ρ = π(a|s)/b(a|s) ∈ {0, 7};
* semi-gradient DP (expected update under π with uniform state weighting):
      w ← w + α/7 Σ_s (E_π[R + γ v(s') | s] − v(s)) x(s).

Both diverge from w0 = (1, 1, 1, 1, 1, 1, 10, 1) with α = 0.01 (Fig. 11.2 shows w_8 ≈ 345 after 1000
TD steps and ≈ 335 after 1000 DP sweeps). For contrast: the same methods on-policy (evaluating b under
its own state distribution) converge, and the full gradient (here: residual gradient on the Bellman
error, since π is deterministic) converges too.

Indices are 0-based in code: upper states 0..5, lower state 6; weights w[0..7] are S&B's w_1..w_8.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from rlcourse.semi_gradient.finite_mdp import FiniteMDPEnv, linear_mrp
from rlcourse.semi_gradient.gradients import GRADIENTS_V, GradientKind, expected_trajectory

DASHED, SOLID = 0, 1
N_STATES, LOWER = 7, 6
GAMMA = 0.99
ALPHA = 0.01
W0 = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 10.0, 1.0])
P_SOLID = 1.0 / 7.0
BEHAVIOUR = np.tile([1.0 - P_SOLID, P_SOLID], (N_STATES, 1))  # b(a|s), shape (7, 2)
TARGET = np.tile([0.0, 1.0], (N_STATES, 1))  # π(a|s): always solid
UNIFORM = np.full(N_STATES, 1.0 / N_STATES)  # b's state distribution (and start)


def baird_features() -> np.ndarray:
    """x(s) for the 7 states, shape (7, 8): x(i) = 2 e_i + e_8 (i < 6), x(7) = e_7 + 2 e_8."""
    x = np.zeros((N_STATES, 8))
    x[np.arange(6), np.arange(6)] = 2.0
    x[:6, 7] = 1.0
    x[LOWER, 6], x[LOWER, 7] = 1.0, 2.0
    return x


class BairdEnv(FiniteMDPEnv):
    """Baird's 7-state star MDP: action 0 = dashed (to a uniform upper state), 1 = solid (to state 6).

    Continuing (never terminates), all rewards 0, start state uniform. Observation = state index;
    ``features`` are :func:`baird_features`.
    """

    def __init__(self):
        p = np.zeros((2, N_STATES, N_STATES))
        p[DASHED, :, :6] = 1.0 / 6.0
        p[SOLID, :, LOWER] = 1.0
        super().__init__(
            p,
            np.zeros_like(p),
            start=UNIFORM,
            terminal=np.zeros(N_STATES, dtype=bool),
            observation_of_state=np.arange(N_STATES),
            features=baird_features(),
            state_names=[f"s{i + 1}" for i in range(N_STATES)],
        )


def run_off_policy_td(
    steps: int = 1000,
    seed: int = 0,
    alpha: float = ALPHA,
    gamma: float = GAMMA,
    w0: np.ndarray = W0,
    gradient: GradientKind = "semi",
    on_policy: bool = False,
) -> np.ndarray:
    """TD(0) on ``rlcourse/Baird-v0`` following b: w ← w − α ρ ∂E/∂w after every step.

    ρ = π(a|s)/b(a|s) (7 for solid, 0 for dashed); with ``on_policy=True`` the target is b itself and
    ρ = 1. ``gradient`` is ``"semi"`` (off-policy semi-gradient TD, S&B Fig. 11.2) or ``"full"``.
    The seed drives both the behaviour policy and the environment (through independent streams).

    Returns:
        weights after every step, shape (steps + 1, 8); row 0 is ``w0``.
    """
    grad_fn = GRADIENTS_V[gradient]
    rng = np.random.default_rng(seed)
    env = gym.make("rlcourse/Baird-v0")
    x = env.unwrapped.features
    target = BEHAVIOUR if on_policy else TARGET
    w = np.array(w0, dtype=float)
    trajectory = np.empty((steps + 1, len(w)))
    trajectory[0] = w
    obs, _ = env.reset(seed=int(rng.integers(2**31)))  # its own stream: b's draws stay independent
    for t in range(steps):
        action = SOLID if rng.random() < P_SOLID else DASHED
        obs_next, reward, terminated, _, _ = env.step(action)
        rho = target[obs, action] / BEHAVIOUR[obs, action]
        w = w - alpha * rho * grad_fn(w, x[obs], reward, x[obs_next], terminated, gamma)
        trajectory[t + 1] = w
        obs = obs_next
    env.close()
    return trajectory


def run_dp(
    sweeps: int = 1000,
    alpha: float = ALPHA,
    gamma: float = GAMMA,
    w0: np.ndarray = W0,
    gradient: GradientKind = "semi",
    on_policy: bool = False,
) -> np.ndarray:
    """Expected-update sweeps w ← w − α E_{s~uniform}[∂E/∂w] under π (or b with ``on_policy=True``).

    ``gradient="semi"`` is S&B's semi-gradient DP (Fig. 11.2, right); ``"full"``/``"bellman"`` (equal
    here for π, which is deterministic) is the residual gradient of the Bellman error.

    Returns:
        weights after every sweep, shape (sweeps + 1, 8).
    """
    mrp = linear_mrp(BairdEnv(), gamma, policy=BEHAVIOUR if on_policy else TARGET, weighting=UNIFORM)
    return expected_trajectory(mrp, np.asarray(w0, dtype=float), alpha, sweeps, gradient)
