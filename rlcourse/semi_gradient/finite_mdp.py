"""Finite MDPs given by their tables, as gymnasium environments, and their exact expected-update problem.

:class:`FiniteMDPEnv` samples episodes from tables (P, R) (A-split, A-presplit and Baird's counterexample are
ones); :func:`linear_mrp` turns one, under a policy, into the :class:`~rlcourse.semi_gradient.gradients.LinearMRP`
whose expected semi- and full-gradient updates the lecture compares.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rlcourse.semi_gradient.gradients import LinearMRP


class FiniteMDPEnv(gym.Env):
    """A finite MDP given by its tables; the agent observes ``observation_of_state[s]``.

    Args:
        transitions: P[a, s, s'], shape (n_actions, S, S), rows sum to 1.
        rewards: R[a, s, s'], the (deterministic) reward of the transition, shape (n_actions, S, S).
        start: initial state distribution, shape (S,).
        terminal: which states end the episode, shape (S,) bool (they are absorbing).
        observation_of_state: observation emitted in each state, shape (S,) of ints in [0, n_obs).
        features: linear features x(o) per observation, shape (n_obs, J) (terminal rows are usually 0).
        state_names: names of the hidden states, reported in ``info["state"]``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        transitions: np.ndarray,
        rewards: np.ndarray,
        start: np.ndarray,
        terminal: np.ndarray,
        observation_of_state: np.ndarray,
        features: np.ndarray,
        state_names: Sequence[str],
    ):
        self.transitions = np.asarray(transitions, dtype=float)
        self.rewards = np.asarray(rewards, dtype=float)
        self.start = np.asarray(start, dtype=float)
        self.terminal = np.asarray(terminal, dtype=bool)
        self.observation_of_state = np.asarray(observation_of_state, dtype=np.int64)
        self.features = np.asarray(features, dtype=float)
        self.state_names = list(state_names)
        self.observation_space = spaces.Discrete(len(self.features))
        self.action_space = spaces.Discrete(self.transitions.shape[0])
        self._cumulative = np.cumsum(self.transitions, axis=-1)
        self._cumulative_start = np.cumsum(self.start)
        self.state = 0

    def _sample(self, cumulative: np.ndarray) -> int:
        """Inverse-CDF draw from one row of probabilities (cheaper than Generator.choice)."""
        return min(int(np.searchsorted(cumulative, self.np_random.random(), side="right")), len(cumulative) - 1)

    def _observe(self) -> tuple[int, dict]:
        return int(self.observation_of_state[self.state]), {"state": self.state_names[self.state]}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = self._sample(self._cumulative_start)
        return self._observe()

    def step(self, action: int):
        previous = self.state
        self.state = self._sample(self._cumulative[action, previous])
        reward = float(self.rewards[action, previous, self.state])
        obs, info = self._observe()
        return obs, reward, bool(self.terminal[self.state]), False, info


def linear_mrp(
    env: FiniteMDPEnv,
    gamma: float,
    policy: np.ndarray | None = None,
    weighting: np.ndarray | None = None,
) -> LinearMRP:
    """The exact expected-update problem of ``env`` under ``policy`` π[s, a] (default: action 0).

    Args:
        weighting: d(s) for the updates; default the expected number of visits per episode from the
            start distribution, d = μ₀ (I − P)⁻¹ on the non-terminal states (episodic tasks only).
    """
    env = env.unwrapped
    n_actions, n_states, _ = env.transitions.shape
    if policy is None:
        policy = np.eye(n_actions)[np.zeros(n_states, dtype=int)]
    joint = policy.T[:, :, None] * env.transitions  # π(a|s) P(s'|s,a)
    p = joint.sum(axis=0)
    r = np.divide((joint * env.rewards).sum(axis=0), p, out=np.zeros_like(p), where=p > 0)
    if weighting is None:
        live = ~env.terminal
        weighting = np.zeros(n_states)
        weighting[live] = np.linalg.solve((np.eye(live.sum()) - p[np.ix_(live, live)]).T, env.start[live])
    x = env.features[env.observation_of_state]
    return LinearMRP(features=x, transitions=p, rewards=r, weighting=np.asarray(weighting, float), gamma=gamma)
