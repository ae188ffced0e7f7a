"""The TD loss and its two gradients: the semi-gradient (target held fixed) and the full gradient.

Lecture 3, part 2. For a transition (s, a, r, s', a') and a linear model Q(s, a | w) = w_a · φ(s)
(weights w of shape (n_actions, J), features φ of shape (J,)) the online loss is

    E(w) = ½ δ²,     δ = r + γ Q(s', a' | w) − Q(s, a | w)      (δ = r − Q(s, a | w) if s' is terminal).

* the **semi-gradient** differentiates only Q(s, a | w), treating the target as a constant:
      ∂E/∂w = −δ φ(s)                    in row a            (all other rows 0);
* the **full gradient** also differentiates the target:
      ∂E/∂w = −δ φ(s) in row a  +  γ δ φ(s') in row a'  (the two add up when a = a').

Both are gradients OF E: the descent step is w ← w − α ∂E/∂w, which for the semi-gradient is the
SARSA rule w_a ← w_a + α δ φ(s). In torch the semi-gradient is autograd on a loss whose target is
detached — the lecture's StopGradient operator SG{·} (:func:`semi_gradient_loss`).

The same for a linear state-value function v(s | w) = w · x(s) (``*_v`` functions; Baird, A-split),
and in expectation over a finite Markov chain (:class:`LinearMRP`, :func:`expected_gradient`), where
the fixed points of the three rules can be solved for exactly (:func:`fixed_point`):

* ``"semi"``    — semi-gradient TD(0) / DP:      E[δ x(s)] = 0                 (the TD fixed point);
* ``"full"``    — naive residual gradient:       minimises E[δ²]              (Sutton & Barto §11.5);
* ``"bellman"`` — residual gradient with double sampling: minimises E[(E[δ | s])²], the Bellman error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from rlcourse.input_space.linear import q_values

if TYPE_CHECKING:  # torch is imported lazily: the numpy half of this module should not pay for it
    import torch

GradientKind = Literal["semi", "full", "bellman"]


# --------------------------------------------------------------------------------------------------
# Linear Q: one transition (the references of exercise ex2, q1-q3)
# --------------------------------------------------------------------------------------------------
def td_error(
    weights: np.ndarray,
    phi: np.ndarray,
    action: int,
    reward: float,
    phi_next: np.ndarray,
    action_next: int,
    terminated: bool,
    gamma: float,
) -> float:
    """δ = r + γ Q(s', a' | w) − Q(s, a | w), and δ = r − Q(s, a | w) when s' is terminal.

    A terminal state has value 0 by definition, so nothing is bootstrapped from it; ``phi_next`` and
    ``action_next`` are then not used (they may be anything, even ``None``).
    """
    q_sa = q_values(weights, phi)[action]
    q_next = 0.0 if terminated else gamma * q_values(weights, phi_next)[action_next]
    return float(reward + q_next - q_sa)


def semi_gradient(
    weights: np.ndarray,
    phi: np.ndarray,
    action: int,
    reward: float,
    phi_next: np.ndarray,
    action_next: int,
    terminated: bool,
    gamma: float,
) -> np.ndarray:
    """Semi-gradient of E(w) = ½[r + γ SG{Q(s',a'|w)} − Q(s,a|w)]²:  ∂E/∂w_a = −δ φ(s), other rows 0.

    Returns:
        array of the shape of ``weights`` (n_actions, J). Descent w − α·(this) is semi-gradient SARSA.
    """
    delta = td_error(weights, phi, action, reward, phi_next, action_next, terminated, gamma)
    grad = np.zeros(np.shape(weights), dtype=float)
    grad[action] = -delta * np.asarray(phi, dtype=float)
    return grad


def full_gradient(
    weights: np.ndarray,
    phi: np.ndarray,
    action: int,
    reward: float,
    phi_next: np.ndarray,
    action_next: int,
    terminated: bool,
    gamma: float,
) -> np.ndarray:
    """Full gradient of E(w) = ½[r + γ Q(s',a'|w) − Q(s,a|w)]²:  ∂E/∂w = δ (γ ∂Q(s',a')/∂w − ∂Q(s,a)/∂w).

    Row a gets −δ φ(s), row a' gets +γ δ φ(s'); when a = a' both land in the same row,
    δ (γ φ(s') − φ(s)). At a terminal step there is no target term and this equals the semi-gradient.
    """
    grad = semi_gradient(weights, phi, action, reward, phi_next, action_next, terminated, gamma)
    if not terminated:
        delta = td_error(weights, phi, action, reward, phi_next, action_next, terminated, gamma)
        grad[action_next] += gamma * delta * np.asarray(phi_next, dtype=float)  # += : rows may coincide
    return grad


# --------------------------------------------------------------------------------------------------
# The StopGradient operator in torch (q4)
# --------------------------------------------------------------------------------------------------
def _target(q_next: torch.Tensor, reward, gamma: float, terminated) -> torch.Tensor:
    """r + γ (1 − terminated) Q(s', a'): the bootstrap is switched off at terminal steps."""
    import torch

    not_done = 1.0 - torch.as_tensor(terminated, dtype=q_next.dtype)
    return torch.as_tensor(reward, dtype=q_next.dtype) + gamma * not_done * q_next


def semi_gradient_loss(q_sa: torch.Tensor, q_next: torch.Tensor, reward, gamma: float, terminated) -> torch.Tensor:
    """E = ½ [r + γ SG{Q(s',a')} − Q(s,a)]², averaged over a batch: autograd gives the semi-gradient.

    SG is ``detach()``: the target is a constant for autograd, so ∂E/∂w = −δ ∂Q(s,a)/∂w. Works for
    one transition (0-d tensors) or a batch (mean over it, as in DQN).
    """
    target = _target(q_next.detach(), reward, gamma, terminated)
    return 0.5 * ((target - q_sa) ** 2).mean()


def full_gradient_loss(q_sa: torch.Tensor, q_next: torch.Tensor, reward, gamma: float, terminated) -> torch.Tensor:
    """E = ½ [r + γ Q(s',a') − Q(s,a)]² without StopGradient: autograd gives the full gradient."""
    target = _target(q_next, reward, gamma, terminated)
    return 0.5 * ((target - q_sa) ** 2).mean()


def autograd_gradient(
    loss_fn: Callable[..., torch.Tensor],
    weights: np.ndarray,
    phi: np.ndarray,
    action: int,
    reward: float,
    phi_next: np.ndarray,
    action_next: int,
    terminated: bool,
    gamma: float,
) -> np.ndarray:
    """∂loss/∂w by torch autograd for the linear model Q(s,a|w) = w_a · φ(s), as a numpy array.

    ``loss_fn(q_sa, q_next, reward, gamma, terminated)`` is :func:`semi_gradient_loss`,
    :func:`full_gradient_loss` or a student's version; the result is comparable with
    :func:`semi_gradient` / :func:`full_gradient` on the same transition.
    """
    import torch

    w = torch.tensor(np.asarray(weights, dtype=np.float64), requires_grad=True)
    loss = loss_fn(*linear_q_pair(w, phi, action, phi_next, action_next), reward, gamma, terminated)
    loss.backward()
    return w.grad.numpy().copy()


def linear_q_pair(
    w: torch.Tensor, phi: np.ndarray, action, phi_next: np.ndarray, action_next
) -> tuple[torch.Tensor, torch.Tensor]:
    """Q(s, a | w) = w_a · φ(s) and Q(s', a' | w) = w_a' · φ(s') as float64 tensors in the graph of ``w``:
    for one transition (``action`` an int, φ of shape (J,)) or a batch (actions (N,), φ (N, J))."""
    import torch

    x = torch.as_tensor(np.asarray(phi, dtype=np.float64))
    x_next = torch.as_tensor(np.asarray(phi_next, dtype=np.float64))
    a, a_next = torch.as_tensor(np.asarray(action)), torch.as_tensor(np.asarray(action_next))
    return (w[a] * x).sum(dim=-1), (w[a_next] * x_next).sum(dim=-1)


# --------------------------------------------------------------------------------------------------
# Linear V: sampled transitions (batched over leading axes)
# --------------------------------------------------------------------------------------------------
def td_error_v(w: np.ndarray, x: np.ndarray, reward, x_next: np.ndarray, terminated, gamma: float) -> np.ndarray:
    """δ = r + γ v(s'|w) − v(s|w) for v(s|w) = w · x(s); no bootstrap where ``terminated``.

    w (J,) and x, x_next (..., J) broadcast; returns δ of shape (...) (a 0-d array for one transition).
    """
    v = np.sum(w * x, axis=-1)
    v_next = np.where(terminated, 0.0, np.sum(w * x_next, axis=-1))
    return np.asarray(reward + gamma * v_next - v)


def semi_gradient_v(w: np.ndarray, x: np.ndarray, reward, x_next: np.ndarray, terminated, gamma: float) -> np.ndarray:
    """∂E/∂w with the target held fixed: −δ x(s). Descent w − α·(this) is semi-gradient TD(0)."""
    delta = td_error_v(w, x, reward, x_next, terminated, gamma)
    return -delta[..., None] * x


def full_gradient_v(w: np.ndarray, x: np.ndarray, reward, x_next: np.ndarray, terminated, gamma: float) -> np.ndarray:
    """Full ∂E/∂w = δ (γ x(s') − x(s)) (γ x(s') dropped at terminal steps): the naive residual gradient."""
    delta = td_error_v(w, x, reward, x_next, terminated, gamma)
    bootstrap = np.where(np.asarray(terminated)[..., None], 0.0, gamma * np.asarray(x_next))
    return delta[..., None] * (bootstrap - x)


GRADIENTS_V = {"semi": semi_gradient_v, "full": full_gradient_v}


# --------------------------------------------------------------------------------------------------
# Linear V in expectation over a finite Markov chain
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LinearMRP:
    """A finite Markov reward process seen through linear features.

    Terminal states are ordinary absorbing states with zero features (so v = 0 there and nothing is
    bootstrapped) and zero weight in ``d``.

    Attributes:
        features: x(s), shape (S, J).
        transitions: P[s, s'] of the policy being evaluated, shape (S, S), rows sum to 1.
        rewards: R[s, s'], expected reward of the transition s → s', shape (S, S).
        weighting: d(s) ≥ 0, how often s is updated (the on-policy distribution, or the behaviour
            policy's for off-policy learning), shape (S,).
        gamma: discount factor.
    """

    features: np.ndarray
    transitions: np.ndarray
    rewards: np.ndarray
    weighting: np.ndarray
    gamma: float

    def values(self, w: np.ndarray) -> np.ndarray:
        """v(s | w) = x(s) · w for every state, shape (S,)."""
        return self.features @ w

    def td_errors(self, w: np.ndarray) -> np.ndarray:
        """δ(s, s') = R[s, s'] + γ v(s') − v(s), shape (S, S)."""
        v = self.values(w)
        return self.rewards + self.gamma * v[None, :] - v[:, None]

    def true_values(self) -> np.ndarray:
        """v_π = (I − γP)⁻¹ r̄ on the non-terminal states (terminal rows give 0)."""
        live = self.weighting > 0
        p = self.transitions[np.ix_(live, live)]
        r_bar = (self.transitions * self.rewards).sum(axis=1)[live]
        v = np.zeros(len(self.weighting))
        v[live] = np.linalg.solve(np.eye(live.sum()) - self.gamma * p, r_bar)
        return v


def expected_gradient(mrp: LinearMRP, w: np.ndarray, kind: GradientKind = "semi") -> np.ndarray:
    """Expected gradient over s ~ d, s' ~ P(s, ·):

    semi:    g = −Σ_s d(s) Σ_s' P δ(s,s') x(s)
    full:    g =  Σ_s d(s) Σ_s' P δ(s,s') (γ x(s') − x(s))          = ∇ ½ E_d[δ²]
    bellman: g =  Σ_s d(s) δ̄(s) (γ Σ_s' P x(s') − x(s)),  δ̄(s) = Σ_s' P δ(s,s')   = ∇ ½ E_d[δ̄²]
    """
    x, p, d, gamma = mrp.features, mrp.transitions, mrp.weighting, mrp.gamma
    pd = p * mrp.td_errors(w)  # P(s,s') δ(s,s')
    mean_delta = pd.sum(axis=1)  # δ̄(s)
    if kind == "semi":
        return -x.T @ (d * mean_delta)
    if kind == "full":
        return gamma * x.T @ (d @ pd) - x.T @ (d * mean_delta)
    if kind == "bellman":
        return (gamma * p @ x - x).T @ (d * mean_delta)
    raise ValueError(f"unknown gradient kind {kind!r}; use 'semi', 'full' or 'bellman'")


def expected_trajectory(
    mrp: LinearMRP, w0: np.ndarray, alpha: float, sweeps: int, kind: GradientKind = "semi"
) -> np.ndarray:
    """Expected-update (DP-like) descent w_{k+1} = w_k − α g(w_k); returns all w_k, shape (sweeps+1, J)."""
    w = np.empty((sweeps + 1, len(w0)))
    w[0] = w0
    for k in range(sweeps):
        w[k + 1] = w[k] - alpha * expected_gradient(mrp, w[k], kind)
    return w


def fixed_point(mrp: LinearMRP, kind: GradientKind = "semi") -> np.ndarray:
    """The weights where the expected gradient vanishes (minimum-norm solution if not unique).

    semi:    Xᵀ D (X − γ P X) w = Xᵀ D r̄                       (the TD fixed point);
    full:    least squares of √(d(s) P(s,s')) [R + (γ x(s') − x(s)) w];
    bellman: least squares of √d(s) [r̄(s) + (γ P X − X)(s) w].
    """
    x, p, d = mrp.features, mrp.transitions, mrp.weighting  # (not expected_gradient's line: that one is withheld)
    gamma, r_bar = mrp.gamma, (p * mrp.rewards).sum(axis=1)
    if kind == "semi":
        a = x.T @ (d[:, None] * (x - gamma * p @ x))
        return np.linalg.lstsq(a, x.T @ (d * r_bar), rcond=None)[0]
    if kind == "full":
        weight = np.sqrt(d[:, None] * p).reshape(-1)  # one row per (s, s')
        design = (gamma * x[None, :, :] - x[:, None, :]).reshape(-1, x.shape[1])
        return np.linalg.lstsq(weight[:, None] * design, -weight * mrp.rewards.reshape(-1), rcond=None)[0]
    if kind == "bellman":
        sd = np.sqrt(d)
        return np.linalg.lstsq(sd[:, None] * (gamma * p @ x - x), -sd * r_bar, rcond=None)[0]
    raise ValueError(f"unknown gradient kind {kind!r}; use 'semi', 'full' or 'bellman'")
