"""Tabular Q-learning and SARSA on the terrain grid, and the thesis's Table 2.1 (path, cost, % of maps solved).

The thesis's set-up (§2.1.2): α = 1, ε-greedy with ε = 0.2, 10 000 episodes from uniformly random start cells,
γ = 0.8 (its SARSA used γ = 0.3 on 5×5–15×15 and 0.8 on 25×25). After learning, the greedy path from the
top-left start is followed; a map counts as solved ("% converge") when that path reaches the goal.
The thesis gives no episode cap; here an episode ends after N² steps (``max_steps``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np

from rlcourse.apprenticeship.terrain import PUNISHMENT, check_terrain, grid_transitions, random_terrain, step_rewards

# Table 2.1: (path cells, cost, % of maps reaching the goal) per size, Q-learning and SARSA (SARSA 25×25 at γ = 0.8)
THESIS_TABLE_2_1 = {
    5: {"q": (9, 12.3, 100), "sarsa": (9, 18.0, 100)},
    10: {"q": (19, 23.4, 100), "sarsa": (23.667, 38.8, 60)},
    15: {"q": (29, 32.2, 100), "sarsa": (60.75, 80.0, 40)},
    25: {"q": (49, 51.3, 100), "sarsa": (63.2, 101.0, 50)},
}


@nb.njit(cache=True)
def _epsilon_greedy(q_row, epsilon):
    """A random action with probability ε, else a greedy one (ties broken at random, not towards action 0)."""
    n = q_row.shape[0]
    if np.random.random() < epsilon:
        return np.random.randint(n)
    best = q_row.max()
    ties = np.flatnonzero(q_row == best)
    return ties[np.random.randint(ties.shape[0])]


@nb.njit(cache=True)
def _td_control(next_state, rewards, goal, gamma, alpha, epsilon, n_episodes, max_steps, on_policy, seed):
    np.random.seed(seed)  # numba's own generator (NumPy's global one is untouched), seeded per call
    n_states, n_actions = rewards.shape
    q = np.zeros((n_states, n_actions))
    for _ in range(n_episodes):
        s = np.random.randint(n_states - 1)  # any cell but the goal, which is the last one
        a = _epsilon_greedy(q[s], epsilon)
        for _ in range(max_steps):
            s_next = next_state[s, a]
            if s_next == goal:  # terminal: Q(goal, ·) = 0
                q[s, a] += alpha * (rewards[s, a] - q[s, a])
                break
            a_next = _epsilon_greedy(q[s_next], epsilon)
            bootstrap = q[s_next, a_next] if on_policy else q[s_next].max()
            q[s, a] += alpha * (rewards[s, a] + gamma * bootstrap - q[s, a])
            s, a = s_next, a_next
    return q


def td_control(
    terrain: np.ndarray,
    method: str = "q",
    gamma: float = 0.8,
    alpha: float = 1.0,
    epsilon: float = 0.2,
    n_episodes: int = 10_000,
    max_steps: int | None = None,
    seed: int = 0,
    **reward_kwargs,
) -> np.ndarray:
    """Q[s, a] after ``n_episodes`` of tabular TD control on one map.

    Q-learning (``method="q"``, thesis eq. 2.5):  Q(s,a) ← Q(s,a) + α[r + γ max_a' Q(s',a') − Q(s,a)]
    SARSA (``method="sarsa"``, eq. 2.6):           Q(s,a) ← Q(s,a) + α[r + γ Q(s',a') − Q(s,a)],  a' ~ ε-greedy
    ``reward_kwargs`` (goal_reward, punishment_weight) go to :func:`~rlcourse.apprenticeship.terrain.step_rewards`.
    """
    if method not in ("q", "sarsa"):
        raise ValueError(f"method must be 'q' (Q-learning) or 'sarsa'; got {method!r}")
    terrain = check_terrain(terrain)
    rewards = step_rewards(terrain, **reward_kwargs)
    steps = terrain.size if max_steps is None else int(max_steps)
    return _td_control(
        grid_transitions(len(terrain)),
        rewards,
        terrain.size - 1,
        float(gamma),
        float(alpha),
        float(epsilon),
        int(n_episodes),
        steps,
        method == "sarsa",
        int(seed),
    )


@dataclass
class GreedyPath:
    cells: list[int]  # visited cells, start and (if reached) goal included
    reached: bool  # whether the greedy path reaches the goal (the thesis's "converge")
    cost: float  # Σ punishment of the cells entered (the start's is not paid)

    @property
    def length(self) -> int:  # cells on the path, as the thesis counts (2N − 1 for a shortest path)
        return len(self.cells)


def greedy_path(terrain: np.ndarray, q: np.ndarray) -> GreedyPath:
    """Follow argmax_a Q(s, a) from the top-left start until the goal or a cell repeats (a loop never arrives)."""
    terrain = check_terrain(terrain)
    next_state, goal = grid_transitions(len(terrain)), terrain.size - 1
    cells, seen = [0], {0}
    while cells[-1] != goal:
        s = int(next_state[cells[-1], int(np.argmax(q[cells[-1]]))])
        if s in seen:
            break
        cells.append(s)
        seen.add(s)
    return GreedyPath(cells, cells[-1] == goal, float(PUNISHMENT[terrain.ravel()[cells[1:]]].sum()))


@dataclass
class TableRow:
    size: int
    method: str
    gamma: float
    alpha: float
    path: float  # mean path cells over the maps solved (nan if none)
    cost: float  # mean cost over the maps solved
    solved: float  # % of maps whose greedy path reaches the goal
    n_maps: int


def table_2_1_row(
    size: int,
    method: str,
    gamma: float = 0.8,
    alpha: float = 1.0,
    seeds: Sequence[int] = range(10),
    n_episodes: int = 10_000,
) -> TableRow:
    """One row of Table 2.1: ``method`` on the maps ``random_terrain(size, seed)``, learning seeded by ``seed``."""
    paths = [
        greedy_path(t, td_control(t, method, gamma, alpha, n_episodes=n_episodes, seed=seed))
        for seed in seeds
        for t in [random_terrain(size, seed)]
    ]
    solved = [p for p in paths if p.reached]
    length, cost = np.mean([[p.length, p.cost] for p in solved], axis=0) if solved else (np.nan, np.nan)
    return TableRow(
        size, method, gamma, alpha, float(length), float(cost), 100.0 * len(solved) / len(paths), len(paths)
    )
