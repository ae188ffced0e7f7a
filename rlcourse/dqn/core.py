"""The pieces of deep Q-learning (Mnih et al. 2015) that a student writes in ex4.

The semi-gradient on the error of Q-learning with a frozen target network θ_old,

    E(w) = ½ [ r + γ (1 − terminated) max_a' Q(s', a' | θ_old) − Q(s, a | w) ]²,

averaged over a minibatch replayed from a buffer of stored transitions (s, a, r, s', terminated).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

ArrayLike = np.ndarray | torch.Tensor


# --------------------------------------------------------------------------------------------
# Replay memory
# --------------------------------------------------------------------------------------------
class ReplayBuffer:
    """Preallocated ring buffer of transitions (s, a, r, s', terminated).

    ``push`` writes at position ``i = n_pushed mod capacity``, so a full buffer overwrites the
    oldest transition. ``sample(B)`` draws B indices uniformly (with replacement) from the filled
    part, with the buffer's own seeded ``np.random.Generator``.
    """

    def __init__(self, capacity: int, obs_dim: int, seed: int | None = None):
        self.capacity = int(capacity)
        self.obs = np.zeros((self.capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((self.capacity, obs_dim), dtype=np.float32)
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.terminated = np.zeros(self.capacity, dtype=np.float32)
        self.rng = np.random.default_rng(seed)
        self.pos = 0  # where the next transition goes
        self.size = 0  # how many slots are filled

    def push(self, obs, action: int, reward: float, next_obs, terminated: bool) -> None:
        i = self.pos
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminated[i] = terminated
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int) -> dict[str, np.ndarray]:
        idx = self.rng.integers(0, self.size, size=batch_size)
        return {
            "obs": self.obs[idx],
            "action": self.action[idx],
            "reward": self.reward[idx],
            "next_obs": self.next_obs[idx],
            "terminated": self.terminated[idx],
        }

    def __len__(self) -> int:
        return self.size


def batch_to_torch(batch: dict) -> dict[str, torch.Tensor]:
    """Convert a sampled batch (numpy or lists) to tensors: float32 everywhere, int64 actions."""
    out = {}
    for key, value in batch.items():
        dtype = np.int64 if key == "action" else np.float32
        # from_numpy shares memory (no copy) when the buffer already stores the right dtype
        out[key] = torch.from_numpy(np.ascontiguousarray(value, dtype=dtype))
    return out


# --------------------------------------------------------------------------------------------
# Targets
# --------------------------------------------------------------------------------------------
def _max_over_actions(q: ArrayLike) -> ArrayLike:
    return q.amax(dim=1) if isinstance(q, torch.Tensor) else np.max(q, axis=1)


def dqn_targets(rewards: ArrayLike, next_q_target: ArrayLike, terminated: ArrayLike, gamma: float) -> ArrayLike:
    """y = r + γ (1 − terminated) max_a' Q_target(s', a')   (numpy arrays or torch tensors).

    ``next_q_target`` has shape (B, n_actions); a terminal s' has value 0, so no bootstrap.
    """
    return rewards + gamma * (1.0 - terminated) * _max_over_actions(next_q_target)


def double_dqn_targets(
    rewards: ArrayLike, next_q_online: ArrayLike, next_q_target: ArrayLike, terminated: ArrayLike, gamma: float
) -> ArrayLike:
    """Double DQN (van Hasselt et al. 2016): the online net picks a', the target net values it.

    y = r + γ (1 − terminated) Q_target(s', argmax_a' Q_online(s', a')).
    """
    if isinstance(next_q_target, torch.Tensor):
        best = next_q_online.argmax(dim=1, keepdim=True)
        value = next_q_target.gather(1, best).squeeze(1)
    else:
        best = np.argmax(next_q_online, axis=1)
        value = np.take_along_axis(next_q_target, best[:, None], axis=1)[:, 0]
    return rewards + gamma * (1.0 - terminated) * value


# --------------------------------------------------------------------------------------------
# Loss
# --------------------------------------------------------------------------------------------
def dqn_loss(
    q_net: nn.Module,
    target_net: nn.Module,
    batch: dict,
    gamma: float,
    *,
    double: bool = False,
    huber: bool = False,
    targets_fn=None,
) -> torch.Tensor:
    """Semi-gradient loss  mean_j ℓ(Q(s_j, a_j | w) − y_j)  with ℓ(δ) = ½ δ² (default) or Huber.

    The targets y are computed under ``torch.no_grad()`` (the StopGradient of the lecture), so
    the gradient flows only through Q(s, a | w) of the taken actions. ``targets_fn`` replaces
    :func:`dqn_targets` (or :func:`double_dqn_targets` when ``double``) with the same signature.
    """
    b = batch_to_torch(batch) if not isinstance(batch.get("obs"), torch.Tensor) else batch
    q_taken = q_net(b["obs"]).gather(1, b["action"].long()[:, None]).squeeze(1)
    with torch.no_grad():
        next_q_target = target_net(b["next_obs"])
        if double:
            fn = targets_fn or double_dqn_targets
            y = fn(b["reward"], q_net(b["next_obs"]), next_q_target, b["terminated"], gamma)
        else:
            fn = targets_fn or dqn_targets
            y = fn(b["reward"], next_q_target, b["terminated"], gamma)
    if huber:
        return nn.functional.smooth_l1_loss(q_taken, y)
    return 0.5 * nn.functional.mse_loss(q_taken, y)


def double_dqn_loss(q_net: nn.Module, target_net: nn.Module, batch: dict, gamma: float, **kwargs) -> torch.Tensor:
    """:func:`dqn_loss` with double-DQN targets."""
    return dqn_loss(q_net, target_net, batch, gamma, double=True, **kwargs)


# --------------------------------------------------------------------------------------------
# Exploration
# --------------------------------------------------------------------------------------------
def linear_epsilon(step: int, start: float, end: float, duration: int) -> float:
    """ε(t) = start + (end − start) · min(t / duration, 1): linear, then constant at ``end``."""
    if duration <= 0:
        return float(end)
    return float(start + (end - start) * min(step / duration, 1.0))


# --------------------------------------------------------------------------------------------
# Network and target updates
# --------------------------------------------------------------------------------------------
class QNetwork(nn.Module):
    """MLP s ↦ (Q(s, a_1), …, Q(s, a_m)): one output unit per action, ReLU hidden layers."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int] = (64, 64)):
        super().__init__()
        sizes = [obs_dim, *hidden, n_actions]
        layers: list[nn.Module] = []
        for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
            layers.append(nn.Linear(n_in, n_out))
            if i < len(sizes) - 2:
                layers.append(nn.ReLU())
        self.net = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)

    def numpy_policy(self):
        """Q(s, ·) in numpy for one state (acting), sharing memory with the torch weights.

        Acting one state at a time through torch costs tens of µs of dispatch; the numpy views
        stay current because optimisers and ``load_state_dict`` update parameters in place.
        """
        linears = [m for m in self.net if isinstance(m, nn.Linear)]
        weights = [(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in linears]

        def q_values(obs: np.ndarray) -> np.ndarray:
            h = obs
            for k, (w, b) in enumerate(weights):
                h = (w @ h if h.ndim == 1 else h @ w.T) + b  # matvec for the acting state
                if k < len(weights) - 1:
                    h = np.maximum(h, 0.0)
            return h

        return q_values


def hard_update(target_net: nn.Module, q_net: nn.Module) -> None:
    """θ_old ← w  (copy the fast network onto the slow one, in place)."""
    with torch.no_grad():
        for t, p in zip(target_net.parameters(), q_net.parameters()):
            t.copy_(p)


def polyak_update(target_net: nn.Module, q_net: nn.Module, tau: float) -> None:
    """θ_old ← (1 − τ) θ_old + τ w  (soft update; τ = 1 is the hard update)."""
    with torch.no_grad():
        t_params = list(target_net.parameters())
        torch._foreach_lerp_(t_params, list(q_net.parameters()), tau)
