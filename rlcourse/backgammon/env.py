"""``rlcourse/Backgammon-v0``: the agent plays player 0 against a fixed opponent.

Observation: the 198-unit encoding of the position with the agent to move (dice in ``info``).
Action: an index into ``info["afterstates"]``, the legal afterstates of the agent's roll in a fixed
order; ``info["action_mask"]`` marks the valid indices. An index beyond them wraps around
(``action % n``), so any sampled action is playable. ``opponent``: an agent or a name for
:func:`rlcourse.backgammon.agents.make_agent`. Reward 1 when the agent wins, else 0 (V is the
probability of winning); ``info["points"]`` gives 1/2/3 for single/gammon/backgammon at the end.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .agents import make_agent
from .board import initial_board
from .encoding import encode
from .fast import afterstates_fast
from .rules import game_points, opening_roll, roll

MAX_ACTIONS = 4096  # random play reaches ~900 afterstates at most; more are cut off (never seen)


class BackgammonEnv(gym.Env):
    metadata = {"render_modes": ["ansi"], "render_fps": 1}

    def __init__(self, opponent="random", render_mode: str | None = None):
        self.opponent = make_agent(opponent)  # an agent, or "random" / "pubeval" / "gnubg:expert" / a .npz
        self.render_mode = render_mode
        self.observation_space = spaces.Box(0.0, 7.5, shape=(198,), dtype=np.float32)
        self.action_space = spaces.Discrete(MAX_ACTIONS)

    def _obs_info(self, points: int = 0):
        mask = np.zeros(MAX_ACTIONS, dtype=bool)
        mask[: len(self._options)] = True
        info = {
            "dice": self._dice,
            "board": self.board.copy(),
            "afterstates": self._options,
            "action_mask": mask,
            "points": points,
        }
        return encode(self.board, 0), info

    def _opponent_moves(self) -> tuple[int | None, int]:
        """The opponent rolls and moves; then the agent rolls. Returns (winner, points)."""
        dice = roll(self.np_random)
        return self._opponent_turn(dice)

    def _opponent_turn(self, dice) -> tuple[int | None, int]:
        options = afterstates_fast(self.board, dice, 1)
        self.board = options[self.opponent(self.board, dice, 1, options)]
        winner, points = game_points(self.board)
        if winner is None:
            self._roll_for_agent(roll(self.np_random))
        return winner, points

    def _roll_for_agent(self, dice) -> None:
        self._dice = dice
        self._options = afterstates_fast(self.board, dice, 0)[:MAX_ACTIONS]

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if hasattr(self.opponent, "reset"):
            self.opponent.reset(int(self.np_random.integers(2**31)))
        self.board = initial_board()
        first, dice = opening_roll(self.np_random)
        if first == 0:
            self._roll_for_agent(dice)
        else:
            self._opponent_turn(dice)
        return self._obs_info()

    def step(self, action):
        self.board = self._options[int(action) % len(self._options)]
        winner, points = game_points(self.board)
        if winner is None:
            winner, points = self._opponent_moves()
        if winner is not None:
            self._options = self.board[None]
            obs, info = self._obs_info(points)
            return obs, float(winner == 0), True, False, info
        obs, info = self._obs_info()
        return obs, 0.0, False, False, info

    def render(self):
        from .board import render

        return render(self.board)
