"""TD-Gammon's value network and the TD(λ) step.

V(s) = σ(w₂·h + b₂), h = σ(W₁ x(s) + b₁): the estimated probability that player 0 wins from s
(x(s) is the 198-unit encoding, 40 hidden units). Parameters are one flat float32 vector with views
``[W1 (H,198), b1 (H,), w2 (H,), b2 (1,)]``, so the trace and weight updates are single numpy ops.
numpy rather than torch: for one position and for the ~20 afterstates of a move, numpy's call
overhead is far below torch's (measured in ``rlcourse bench backgammon``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .encoding import N_INPUTS


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-z))


class VNet:
    """198-H-1 sigmoid network; ``params`` = [W1, b1, w2, b2] (views of ``theta``)."""

    def __init__(self, n_hidden: int = 40, seed: int = 0, scale: float = 0.1):
        self.n_hidden = n_hidden
        rng = np.random.default_rng(seed)
        self.theta = rng.uniform(-scale, scale, size=n_hidden * (N_INPUTS + 2) + 1).astype(np.float32)

    # ------------------------------------------------------------------ views
    @property
    def params(self) -> list[np.ndarray]:
        H, n = self.n_hidden, self.n_hidden * N_INPUTS
        t = self.theta
        return [t[:n].reshape(H, N_INPUTS), t[n : n + H], t[n + H : n + 2 * H], t[n + 2 * H :]]

    @params.setter
    def params(self, values: list[np.ndarray]) -> None:
        self.theta[:] = np.concatenate([np.asarray(v, dtype=np.float32).ravel() for v in values])

    # ------------------------------------------------------------------ evaluation
    def forward(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Hidden activations (n, H) and values (n,) for encodings X (n, 198)."""
        W1, b1, w2, b2 = self.params
        h = _sigmoid(X @ W1.T + b1)
        return h, _sigmoid(h @ w2 + b2[0])

    def value(self, X: np.ndarray) -> np.ndarray:
        """V for a batch (n, 198) -> (n,), or for one encoding (198,) -> scalar array."""
        X = np.asarray(X, dtype=np.float32)
        return self.forward(X)[1]

    def grad_from(self, x: np.ndarray, h: np.ndarray, v: float, out: np.ndarray | None = None) -> np.ndarray:
        """∇θ V(s) (flat) from the forward pass (x, h, v) of one position, by backpropagation:
        ∂V/∂b₂ = V(1-V), ∂V/∂w₂ = V(1-V) h, ∂V/∂b₁ = V(1-V) w₂ h(1-h), ∂V/∂W₁ = ∂V/∂b₁ ⊗ x."""
        H, n = self.n_hidden, self.n_hidden * N_INPUTS
        g = np.empty_like(self.theta) if out is None else out
        gv = v * (1.0 - v)
        dz1 = gv * self.theta[n + H : n + 2 * H] * h * (1.0 - h)
        np.outer(dz1, x, out=g[:n].reshape(H, N_INPUTS))
        g[n : n + H] = dz1
        g[n + H : n + 2 * H] = gv * h
        g[n + 2 * H] = gv
        return g

    def grads(self, x: np.ndarray) -> list[np.ndarray]:
        """∇V(s) as a list shaped like ``params`` (for one encoding x)."""
        x = np.asarray(x, dtype=np.float32)
        h, v = self.forward(x[None])
        g = self.grad_from(x, h[0], float(v[0]))
        H, n = self.n_hidden, self.n_hidden * N_INPUTS
        return [g[:n].reshape(H, N_INPUTS), g[n : n + H], g[n + H : n + 2 * H], g[n + 2 * H :]]

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path, **meta) -> None:
        np.savez(path, theta=self.theta, n_hidden=self.n_hidden, **meta)

    @classmethod
    def load(cls, path: str | Path) -> VNet:
        with np.load(path) as f:
            net = cls(int(f["n_hidden"]))
            net.theta[:] = f["theta"]
        return net

    def copy(self) -> VNet:
        net = VNet(self.n_hidden)
        net.theta[:] = self.theta
        return net


def td_lambda_update(
    params: list[np.ndarray],
    traces: list[np.ndarray],
    grads: list[np.ndarray],
    delta: float,
    alpha: float,
    gamma: float,
    lam: float,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """One TD(λ) step with accumulating traces: e ← γλ·e + ∇V(s), then θ ← θ + α·δ·e.

    Returns ``(new_params, new_traces)``; the inputs are not modified."""
    new_traces = [gamma * lam * e + g for e, g in zip(traces, grads)]
    new_params = [w + alpha * delta * e for w, e in zip(params, new_traces)]
    return new_params, new_traces


def td_delta(v: float, v_next: float, outcome: float, terminated: bool) -> float:
    """TD error with γ = 1 and no intermediate reward: δ = outcome − V(s) at the end, V(s') − V(s) else."""
    return (outcome - v) if terminated else (v_next - v)


def choose_move(afterstate_values: np.ndarray, player: int) -> int:
    """Greedy afterstate: player 0 maximises V (= P(player 0 wins)), player 1 minimises it."""
    values = np.asarray(afterstate_values)
    return int(np.argmax(values) if player == 0 else np.argmin(values))
