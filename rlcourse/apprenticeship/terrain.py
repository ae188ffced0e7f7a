"""The terrain gridworld of the apprenticeship-learning thesis (ch. 2): a robot crosses a disaster area.

An N×N grid of cells, each of one of five terrains with the thesis's punishments (sand 1, forest 2, pavement 0,
water 3, debris 4), start in the top-left corner, goal in the bottom-right corner, four moves (up, right, down,
left); a move off the grid leaves the robot where it is. The state is the cell index ``row * N + col``.

The thesis names but does not give its goal reward or punishment weight. Here a step into cell s' pays

    r(s, a, s') = G · [s' = goal] − w · punishment(s'),    w = 1,  G = 10⁷ (``GOAL_REWARD``),

G large enough that at γ = 0.8 reaching the goal sooner always beats cheaper terrain up to 25×25
(G γ^{2(N−1)} (1 − γ²) > w · 4 / (1 − γ)): the optimal path is a shortest one and the terrain decides among
the shortest paths, as the thesis's Q-learning paths (9, 19, 29, 49 cells = 2N − 1) show.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

TERRAINS = ("pavement", "sand", "forest", "water", "debris")
PUNISHMENT = np.array([0.0, 1.0, 2.0, 3.0, 4.0])  # thesis §2.1.2, in the order of TERRAINS
COLORS = np.array([[0, 0, 0], [255, 0, 255], [0, 160, 0], [0, 80, 255], [220, 0, 0]], dtype=np.uint8)  # Fig. 2.1
MOVES = np.array([[-1, 0], [0, 1], [1, 0], [0, -1]])  # up, right, down, left
GOAL_REWARD = 1e7
MIN_SIZE = 2


def _check_size(size: int) -> int:
    if not isinstance(size, (int, np.integer)) or size < MIN_SIZE:
        raise ValueError(f"size must be an integer >= {MIN_SIZE} (an N×N grid); got {size!r}")
    return int(size)


def random_terrain(size: int, seed: int | np.random.Generator | None = None) -> np.ndarray:
    """A map: each cell's terrain index (into TERRAINS) drawn uniformly, shape (size, size)."""
    return np.random.default_rng(seed).integers(len(TERRAINS), size=(_check_size(size),) * 2)


def check_terrain(terrain: np.ndarray) -> np.ndarray:
    """``terrain`` as a square int array of terrain indices, or a ValueError saying what is wrong."""
    terrain = np.asarray(terrain)
    if terrain.ndim != 2 or terrain.shape[0] != terrain.shape[1] or terrain.shape[0] < MIN_SIZE:
        raise ValueError(f"terrain must be a square (N, N) array with N >= {MIN_SIZE}; got shape {terrain.shape}")
    if not np.issubdtype(terrain.dtype, np.integer) or terrain.min() < 0 or terrain.max() >= len(TERRAINS):
        raise ValueError(f"terrain entries must be integers in 0..{len(TERRAINS) - 1} (indices into TERRAINS)")
    return terrain.astype(np.int64)


def grid_transitions(size: int) -> np.ndarray:
    """next_state[s, a] of the deterministic grid, shape (N², 4); off-grid moves stay, the goal is absorbing."""
    size = _check_size(size)
    rows, cols = np.divmod(np.arange(size * size), size)
    r = np.clip(rows[:, None] + MOVES[:, 0], 0, size - 1)
    c = np.clip(cols[:, None] + MOVES[:, 1], 0, size - 1)
    next_state = r * size + c
    next_state[-1] = size * size - 1  # absorbing: IRL's infinite horizon stays there, episodes end there
    return next_state


def step_rewards(terrain: np.ndarray, goal_reward: float = GOAL_REWARD, punishment_weight: float = 1.0) -> np.ndarray:
    """r[s, a] = G·[s' = goal] − w·punishment(s') for the move a from s to s' = next_state[s, a], shape (N², 4)."""
    terrain = check_terrain(terrain)
    next_state = grid_transitions(len(terrain))
    goal = terrain.size - 1
    return goal_reward * (next_state == goal) - punishment_weight * PUNISHMENT[terrain.ravel()][next_state]


def terrain_features(terrain: np.ndarray) -> np.ndarray:
    """φ(s): one-hot terrain (5) and a goal indicator, shape (N², 6) — the features IRL explains rewards with."""
    terrain = check_terrain(terrain)
    phi = np.zeros((terrain.size, len(TERRAINS) + 1))
    phi[np.arange(terrain.size), terrain.ravel()] = 1.0
    phi[-1, -1] = 1.0
    return phi


def render_terrain(terrain: np.ndarray, agent: int | None = None, cell_pixels: int | None = None) -> np.ndarray:
    """An RGB image of the map (thesis Fig. 2.1 colours), start and goal as white dots, the agent as a yellow one."""
    terrain = check_terrain(terrain)
    size = len(terrain)
    px = cell_pixels or max(2, 400 // size)
    image = np.repeat(np.repeat(COLORS[terrain], px, axis=0), px, axis=1)
    lo, hi = px // 4, px - px // 4
    for cell, color in ((0, 255), (terrain.size - 1, 255), (agent, (255, 220, 0))):
        if cell is not None:
            r, c = divmod(int(cell), size)
            image[r * px + lo : r * px + hi, c * px + lo : c * px + hi] = color
    return image


class TerrainGridEnv(gym.Env):
    """The thesis's terrain grid as a gymnasium env (id ``rlcourse/TerrainGrid-v0``).

    Args:
        size: N of the N×N grid (>= 2; the thesis uses 5, 10, 15, 25).
        seed: draws the map (and seeds the env) at construction; ``reset(seed=...)`` draws a new map.
        terrain: a fixed (N, N) map of terrain indices instead of a random one (``size`` is then ignored).
        goal_reward, punishment_weight: G and w of r(s, a, s') (module docstring).
        max_steps: truncation after this many steps (default 4 N²).
        render_mode: None or "rgb_array".
    Observation: the cell index; ``info["terrain"]`` names its terrain.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(
        self,
        size: int = 10,
        seed: int | None = None,
        terrain: np.ndarray | None = None,
        goal_reward: float = GOAL_REWARD,
        punishment_weight: float = 1.0,
        max_steps: int | None = None,
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None; got {render_mode!r}")
        self.size = len(check_terrain(terrain)) if terrain is not None else _check_size(size)
        self.goal_reward, self.punishment_weight = float(goal_reward), float(punishment_weight)
        self.max_steps = 4 * self.size**2 if max_steps is None else int(max_steps)
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(self.size**2)
        self.action_space = spaces.Discrete(len(MOVES))
        self.next_state = grid_transitions(self.size)
        self.goal = self.size**2 - 1
        self._fixed = terrain is not None
        self.terrain = check_terrain(terrain) if self._fixed else None
        if seed is not None or self._fixed:
            super().reset(seed=seed)
            self._set_map(self.terrain if self._fixed else random_terrain(self.size, self.np_random))
        self.state, self._steps = 0, 0

    def _set_map(self, terrain: np.ndarray) -> None:
        self.terrain = terrain
        self.rewards = step_rewards(terrain, self.goal_reward, self.punishment_weight)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if not self._fixed and (seed is not None or self.terrain is None):
            self._set_map(random_terrain(self.size, self.np_random))
        self.state, self._steps = 0, 0
        return self.state, self._info()

    def _info(self) -> dict:
        return {"terrain": TERRAINS[self.terrain.flat[self.state]]}

    def step(self, action: int):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be one of 0..3 (up, right, down, left); got {action!r}")
        reward = float(self.rewards[self.state, action])
        self.state = int(self.next_state[self.state, action])
        self._steps += 1
        terminated = self.state == self.goal
        return self.state, reward, terminated, self._steps >= self.max_steps and not terminated, self._info()

    def render(self):
        if self.render_mode == "rgb_array":
            return render_terrain(self.terrain, self.state)
        return None
