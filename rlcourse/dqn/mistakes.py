"""Typical wrong versions of the ex4 pieces, for measuring what the learning check does with them.

Each keeps the exercise's signature, so it drops into :func:`rlcourse.dqn.check.learning_check`.
The truncation mistake lives in the loop (what is stored as ``terminated``), so it is a config
flag: ``DQNConfig(truncation_bootstraps=False)``.
"""
from __future__ import annotations

import torch
from torch import nn

from rlcourse.dqn.core import ReplayBuffer, batch_to_torch, dqn_targets


def _half_squared(q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return 0.5 * nn.functional.mse_loss(q, y)


def targets_no_terminal_mask(rewards, next_q_target, terminated, gamma):
    """Wrong: y = r + γ max_a' Q_target(s', a') also after termination (the fall keeps value)."""
    return dqn_targets(rewards, next_q_target, 0.0 * terminated, gamma)


def double_targets_select_with_target(rewards, next_q_online, next_q_target, terminated, gamma):
    """Wrong: a' = argmax of the TARGET net — this is plain DQN again, no overestimation fix."""
    return dqn_targets(rewards, next_q_target, terminated, gamma)


def loss_target_not_detached(q_net: nn.Module, target_net: nn.Module, batch: dict,
                             gamma: float) -> torch.Tensor:
    """Wrong: the target is not under no_grad (gradient flows into θ_old's graph)."""
    b = batch_to_torch(batch)
    q_taken = q_net(b["obs"]).gather(1, b["action"][:, None]).squeeze(1)
    y = b["reward"] + gamma * (1 - b["terminated"]) * target_net.requires_grad_(True)(
        b["next_obs"]).amax(dim=1)
    return _half_squared(q_taken, y)


def loss_full_gradient(q_net: nn.Module, target_net: nn.Module, batch: dict,
                       gamma: float) -> torch.Tensor:
    """Wrong: bootstraps from the online net WITH gradient (residual / full gradient)."""
    b = batch_to_torch(batch)
    q_taken = q_net(b["obs"]).gather(1, b["action"][:, None]).squeeze(1)
    y = b["reward"] + gamma * (1 - b["terminated"]) * q_net(b["next_obs"]).amax(dim=1)
    return _half_squared(q_taken, y)


def loss_max_instead_of_taken(q_net: nn.Module, target_net: nn.Module, batch: dict,
                              gamma: float) -> torch.Tensor:
    """Wrong: regresses max_a Q(s, a) instead of Q(s, a_taken) onto the target."""
    b = batch_to_torch(batch)
    q_max = q_net(b["obs"]).amax(dim=1)
    with torch.no_grad():
        y = dqn_targets(b["reward"], target_net(b["next_obs"]), b["terminated"], gamma)
    return _half_squared(q_max, y)


def loss_mse(q_net: nn.Module, target_net: nn.Module, batch: dict, gamma: float) -> torch.Tensor:
    """Correct variant (not a mistake): mean squared TD error without the ½."""
    b = batch_to_torch(batch)
    q_taken = q_net(b["obs"]).gather(1, b["action"][:, None]).squeeze(1)
    with torch.no_grad():
        y = dqn_targets(b["reward"], target_net(b["next_obs"]), b["terminated"], gamma)
    return nn.functional.mse_loss(q_taken, y)


def loss_huber(q_net: nn.Module, target_net: nn.Module, batch: dict, gamma: float) -> torch.Tensor:
    """Correct variant (not a mistake): Huber loss on the TD error, as in Mnih et al. 2015."""
    b = batch_to_torch(batch)
    q_taken = q_net(b["obs"]).gather(1, b["action"][:, None]).squeeze(1)
    with torch.no_grad():
        y = dqn_targets(b["reward"], target_net(b["next_obs"]), b["terminated"], gamma)
    return nn.functional.smooth_l1_loss(q_taken, y)


class BufferStopsWhenFull(ReplayBuffer):
    """Wrong: once full it drops new transitions instead of overwriting the oldest."""

    def push(self, obs, action, reward, next_obs, terminated) -> None:
        if self.size < self.capacity:
            super().push(obs, action, reward, next_obs, terminated)


def epsilon_never_reaching_end(step: int, start: float, end: float, duration: int) -> float:
    """Wrong: ε = start + (end − start)·t/(t + duration) only approaches ``end`` (½-way at t = duration)."""
    return float(start + (end - start) * step / (step + duration))


def epsilon_stuck_at_start(step: int, start: float, end: float, duration: int) -> float:
    """Wrong: ε never leaves ``start`` (e.g. ``step`` is never advanced): a random policy acts."""
    return float(start)


def epsilon_no_clip(step: int, start: float, end: float, duration: int) -> float:
    """Wrong: no clip at ``end``; ε keeps falling and is negative after the duration (greedy)."""
    return float(start + (end - start) * step / duration)


WRONG_PIECES = {
    "no terminal mask": dict(dqn_targets=targets_no_terminal_mask),
    "truncation stored as terminal": dict(config_changes=dict(truncation_bootstraps=False)),
    "target not under no_grad (target net)": dict(dqn_loss=loss_target_not_detached),
    "gradient into the target (online net, full gradient)": dict(dqn_loss=loss_full_gradient),
    "Q of max action instead of taken action": dict(dqn_loss=loss_max_instead_of_taken),
    "buffer stops accepting when full": dict(ReplayBuffer=BufferStopsWhenFull),
    "epsilon approaches end but never reaches it": dict(linear_epsilon=epsilon_never_reaching_end),
    "epsilon stuck at start": dict(linear_epsilon=epsilon_stuck_at_start),
    "epsilon not clipped at end": dict(linear_epsilon=epsilon_no_clip),
}
"""Name → keyword arguments of :func:`learning_check` that plant the mistake."""

CORRECT_VARIANTS = {
    "MSE without the 1/2": dict(dqn_loss=loss_mse),
    "Huber loss": dict(dqn_loss=loss_huber),
}
"""Legitimate alternatives a correct solution may use; the learning check must pass them."""

__all__ = [n for n in dir() if not n.startswith("_") and n not in ("np", "torch", "nn")]
