"""Trajectory optimisation as in guided policy search: iLQR on local linear dynamics fitted from samples.

A *trajectory* is a time-varying linear-Gaussian controller p(u_t | x_t) = N(K_t x_t + k_t, Σ_t). One iteration:
run it a few times, fit x_{t+1} ≈ F_t (x_t, u_t) + f_t by linear regression on the samples around each t, and solve
the LQR problem on that model with the quadratic cost, plus a KL penalty that keeps the new controller near a
reference linear-Gaussian controller (the previous trajectory, or in GPS the policy linearised on the samples).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rlcourse.arm.cost import DEFAULT_WEIGHTS, CostWeights, quadratic_cost, step_costs
from rlcourse.arm.model import ACTION_DIM, HORIZON, ArmSimulator, Condition, initial_state


@dataclass
class LinearGaussianController:
    """p(u_t | x_t) = N(K_t x_t + k_t, Σ_t): K (T, du, dx), k (T, du), cov (T, du, du)."""

    K: np.ndarray
    k: np.ndarray
    cov: np.ndarray

    @classmethod
    def initial(cls, std: float, horizon: int = HORIZON, state_dim: int = 6) -> LinearGaussianController:
        """Zero torque with exploration noise of standard deviation ``std`` per joint."""
        return cls(
            np.zeros((horizon, ACTION_DIM, state_dim)),
            np.zeros((horizon, ACTION_DIM)),
            np.tile(std**2 * np.eye(ACTION_DIM), (horizon, 1, 1)),
        )

    def mean(self, t: int, x: np.ndarray) -> np.ndarray:
        """K_t x + k_t for states x (..., dx)."""
        return x @ self.K[t].T + self.k[t]


def sample_controller(
    controller: LinearGaussianController, condition: Condition, n: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` runs of a controller from a condition's start: states X (n, T, 6) and torques U (n, T, 2)."""
    T = len(controller.k)
    X, U = np.zeros((n, T, 6)), np.zeros((n, T, ACTION_DIM))
    chol = np.linalg.cholesky(controller.cov)
    noise = rng.standard_normal((n, T, ACTION_DIM))
    for i in range(n):
        sim = ArmSimulator(initial_state(condition.angles))
        x = sim.state()
        for t in range(T):
            X[i, t] = x
            U[i, t] = controller.mean(t, x) + chol[t] @ noise[i, t]
            x = sim.step(U[i, t])
    return X, U


def ridge_regression(
    z: np.ndarray, y: np.ndarray, ridge: float = 0.0, prior: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """y ≈ G z + g from samples z (n, dz), y (n, dy), with the slope pulled towards a prior G₀ (zero by default).

    With Δz = z − z̄ and Δy = y − ȳ, G = argmin Σ |Δy − G Δz|² + λ |G − G₀|² = (Δyᵀ Δz + λ G₀)(Δzᵀ Δz + λ I)⁻¹
    and g = ȳ − G z̄: the prior fills the directions the few samples do not span. λ = ``ridge``.
    """
    z_mean, y_mean = z.mean(axis=0), y.mean(axis=0)
    dz, dy = z - z_mean, y - y_mean
    prior = np.zeros((y.shape[1], z.shape[1])) if prior is None else prior
    G = np.linalg.solve(dz.T @ dz + ridge * np.eye(z.shape[1]), (dy.T @ dz + ridge * prior).T).T
    return G, y_mean - G @ z_mean


def fit_linear_dynamics(
    x: np.ndarray, u: np.ndarray, x_next: np.ndarray, ridge: float = 0.0, prior: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Linear dynamics x' ≈ F (x, u) + f fitted on samples x (n, dx), u (n, du), x' (n, dx) by
    :func:`ridge_regression` on z = (x, u): F (dx, dx + du), f (dx,)."""
    x, u, x_next = (np.asarray(a, dtype=float) for a in (x, u, x_next))
    if x.ndim != 2 or u.ndim != 2 or x_next.shape != x.shape or len(u) != len(x):
        raise ValueError(f"samples are x (n, dx), u (n, du), x_next (n, dx); got {x.shape}, {u.shape}, {x_next.shape}")
    return ridge_regression(np.concatenate([x, u], axis=1), x_next, ridge, prior)


def fit_local_linear(
    inputs: np.ndarray, outputs: np.ndarray, window: int = 2, ridge: float = 1e-2
) -> tuple[np.ndarray, np.ndarray]:
    """Time-varying linear fits y_t ≈ G_t z_t + g_t of samples z (n, T, dz) → y (n, T, dy): a regression on the
    samples at times t − window .. t + window with the fit of all times as its prior (λ = ridge · samples).
    GPS uses a Gaussian-mixture prior; one global linear fit is its one-component case."""
    n, T, dz = inputs.shape
    flat = lambda A, ts: A[:, ts].reshape(-1, A.shape[-1])
    everywhere = np.arange(T)
    G_all, _ = ridge_regression(flat(inputs, everywhere), flat(outputs, everywhere))
    G, g = np.zeros((T, outputs.shape[-1], dz)), np.zeros((T, outputs.shape[-1]))
    for t in range(T):
        ts = np.arange(max(0, t - window), min(T, t + window + 1))
        G[t], g[t] = ridge_regression(flat(inputs, ts), flat(outputs, ts), ridge * n * len(ts), G_all)
    return G, g


def fit_time_varying_dynamics(X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x_{t+1} ≈ F_t (x_t, u_t) + f_t for t = 0..T−2 from samples X (n, T, dx), U (n, T, du)."""
    return fit_local_linear(np.concatenate([X[:, :-1], U[:, :-1]], axis=2), X[:, 1:])


def lqr_backward(
    F: np.ndarray, f: np.ndarray, C: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The LQR backward pass for x_{t+1} = F_t τ_t + f_t and cost Σ_t ½ τ_tᵀ C_t τ_t + c_tᵀ τ_t, τ_t = (x_t, u_t).

    With the value V_{t+1}(x) = ½ xᵀ V x + vᵀ x (zero after the last step, t = T − 1):

        Q_ττ = C_t + F_tᵀ V F_t,   q_τ = c_t + F_tᵀ (V f_t + v)
        K_t = −Q_uu⁻¹ Q_ux,         k_t = −Q_uu⁻¹ q_u
        V ← Q_xx + Q_xu K_t,        v ← q_x + Q_xu k_t

    F (T − 1, dx, dx + du), f (T − 1, dx), C (T, dx + du, dx + du), c (T, dx + du). Returns K (T, du, dx),
    k (T, du) and Q_uu (T, du, du), whose inverse is the covariance of the maximum-entropy controller.
    """
    T, n = c.shape
    dx = f.shape[-1] if len(f) else n - ACTION_DIM
    if F.shape != (T - 1, dx, n) or f.shape != (T - 1, dx) or C.shape != (T, n, n):
        raise ValueError(
            f"lqr_backward takes T cost terms and T - 1 transitions: got C {C.shape}, c {c.shape}, F {F.shape}, "
            f"f {f.shape}"
        )
    du = n - dx
    K, k, Quu = np.zeros((T, du, dx)), np.zeros((T, du)), np.zeros((T, du, du))
    V, v = np.zeros((dx, dx)), np.zeros(dx)
    for t in reversed(range(T)):
        Q, q = C[t].copy(), c[t].copy()
        if t < T - 1:
            Q += F[t].T @ V @ F[t]
            q += F[t].T @ (V @ f[t] + v)
        Q_ux, Q_uu = Q[dx:, :dx], Q[dx:, dx:]
        try:
            L = np.linalg.cholesky(Q_uu)
        except np.linalg.LinAlgError:
            raise ValueError(f"Q_uu at t = {t} is not positive definite: give the torques a positive cost") from None
        solve = lambda B: np.linalg.solve(L.T, np.linalg.solve(L, B))  # Q_uu⁻¹ B through its Cholesky factor
        K[t], k[t], Quu[t] = -solve(Q_ux), -solve(q[dx:]), Q_uu
        V = Q[:dx, :dx] + Q[:dx, dx:] @ K[t]
        V = 0.5 * (V + V.T)  # keep V symmetric against round-off
        v = q[:dx] + Q[:dx, dx:] @ k[t]
    return K, k, Quu


def kl_penalised_cost(
    C: np.ndarray, c: np.ndarray, reference: LinearGaussianController, eta: float
) -> tuple[np.ndarray, np.ndarray]:
    """The cost ℓ/η − log p̄(u | x) of GPS's trajectory step, for a reference p̄ = N(K̄ x + k̄, Σ̄), as (C, c).

    Minimising E_p[ℓ/η − log p̄] − H(p) is minimising E_p[ℓ] + η KL(p ‖ p̄): η trades cost against staying near p̄.
    With M = [−K̄, I] (u − K̄x = M τ) and P = Σ̄⁻¹, −log p̄ = ½ τᵀ Mᵀ P M τ − (Mᵀ P k̄)ᵀ τ + const.
    """
    if eta <= 0:
        raise ValueError(f"the KL weight eta is positive, got {eta}")
    T, du, dx = reference.K.shape
    M = np.concatenate([-reference.K, np.tile(np.eye(du), (T, 1, 1))], axis=2)
    P = np.linalg.inv(reference.cov)
    MtP = np.transpose(M, (0, 2, 1)) @ P
    return C / eta + MtP @ M, c / eta - np.einsum("tij,tj->ti", MtP, reference.k)


def lqr_step(
    X: np.ndarray, U: np.ndarray, C: np.ndarray, c: np.ndarray, reference: LinearGaussianController, eta: float
) -> LinearGaussianController:
    """One trajectory update: fit the dynamics on the samples, solve the KL-penalised LQR, Σ_t = Q̃_uu⁻¹."""
    F, f = fit_time_varying_dynamics(X, U)
    K, k, Quu = lqr_backward(F, f, *kl_penalised_cost(C, c, reference, eta))
    return LinearGaussianController(K, k, np.linalg.inv(Quu))


def optimise_trajectory(
    condition: Condition,
    iterations: int,
    n_samples: int,
    rng: np.random.Generator,
    weights: CostWeights = DEFAULT_WEIGHTS,
    eta: float = 1.0,
    std: float = 20.0,
) -> tuple[LinearGaussianController, list[float]]:
    """iLQR from zero torque with noise ``std``: each iteration an :func:`lqr_step` with a KL penalty towards the best
    controller so far. A step that lowers the mean sampled cost is kept and the next one may go twice as far
    (η / 2); a step that does not is dropped and the next one is kept four times closer (4 η) — the accept/reject
    form of GPS's step-size rule. Returns the best controller and the best mean cost after each iteration."""
    C, c = quadratic_cost(condition.target, weights)
    best = LinearGaussianController.initial(std)
    X, U = sample_controller(best, condition, n_samples, rng)
    best_cost, costs = step_costs(X, U, condition.target, weights).sum(axis=1).mean(), []
    for _ in range(iterations):
        candidate = lqr_step(X, U, C, c, best, eta)
        X_new, U_new = sample_controller(candidate, condition, n_samples, rng)
        cost = step_costs(X_new, U_new, condition.target, weights).sum(axis=1).mean()
        if cost < best_cost:
            best, best_cost, X, U, eta = candidate, cost, X_new, U_new, eta / 2
        else:
            eta *= 4
        costs.append(float(best_cost))
    return best, costs
