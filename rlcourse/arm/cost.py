"""The reaching cost, quadratic in the state x = (a1, a2, ȧ1, ȧ2, e_x, e_y) and the torques u:

    ℓ_t(x, u) = ½ w_t |e − g|² + ½ r |u|²,   w_t = w_d ((t + 1) / T)²  (+ w_T at the last step t = T − 1),

with g the target. The thesis's cost has a small torque term, a distance term whose weight grows quadratically with
time, and a binary bonus near the target at the last step; its distance term is the L1L2 norm ½ l2 d² + l1 √(α + d²).
Here the distance term is quadratic and the binary bonus is a quadratic final weight w_T, so ℓ is exactly quadratic
in (x, u) and LQR needs no cost expansion. The weights are defined here (the thesis gives none).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rlcourse.arm.model import ACTION_DIM, HORIZON, STATE_DIM


@dataclass(frozen=True)
class CostWeights:
    distance: float = 1.0  # w_d: the end of the ramp
    final: float = 100.0  # w_T: extra weight on the last step's distance (the thesis's final binary term)
    torque: float = 3e-4  # r: a full 100 N·m torque costs as much as 1.7 units of distance at the ramp's end


DEFAULT_WEIGHTS = CostWeights()


def distance_weights(weights: CostWeights = DEFAULT_WEIGHTS, horizon: int = HORIZON) -> np.ndarray:
    """w_t for t = 0..T−1."""
    w = weights.distance * ((np.arange(horizon) + 1) / horizon) ** 2
    w[-1] += weights.final
    return w


def step_costs(
    states: np.ndarray, actions: np.ndarray, target, weights: CostWeights = DEFAULT_WEIGHTS, times=None
) -> np.ndarray:
    """ℓ_t(x_t, u_t) of trajectories: states (..., n, 6), actions (..., n, 2) → costs (..., n) at ``times`` (n,),
    by default t = 0..n−1 (a whole sample)."""
    distance2 = np.sum((states[..., 4:6] - np.asarray(target)) ** 2, axis=-1)
    times = np.arange(states.shape[-2]) if times is None else np.asarray(times)
    w = distance_weights(weights)[times]
    return 0.5 * w * distance2 + 0.5 * weights.torque * np.sum(actions**2, axis=-1)


def quadratic_cost(target, weights: CostWeights = DEFAULT_WEIGHTS, horizon: int = HORIZON):
    """ℓ_t as ½ τᵀ C_t τ + c_tᵀ τ + const in τ = (x, u): C (T, 8, 8), c (T, 8)."""
    n = STATE_DIM + ACTION_DIM
    w = distance_weights(weights, horizon)
    C = np.zeros((horizon, n, n))
    c = np.zeros((horizon, n))
    C[:, 4, 4] = C[:, 5, 5] = w
    C[:, STATE_DIM:, STATE_DIM:] = weights.torque * np.eye(ACTION_DIM)
    c[:, 4:6] = -w[:, None] * np.asarray(target, dtype=float)
    return C, c
