"""Matches between agents: win rate with a 95 % confidence interval and points per game."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from .board import initial_board
from .fast import afterstates_fast
from .rules import game_points, opening_roll, roll


@dataclass
class EvalResult:
    games: int
    wins: int
    win_rate: float
    ci95: tuple[float, float]  # Wilson score interval
    points_per_game: float  # +1/2/3 per single/gammon/backgammon won, minus those lost
    gammons: int = 0  # won by the agent (backgammons included)
    backgammons: int = 0

    def __str__(self) -> str:
        return (
            f"{100 * self.win_rate:.1f} % [{100 * self.ci95[0]:.1f}, {100 * self.ci95[1]:.1f}] "
            f"over {self.games} games, {self.points_per_game:+.3f} points/game"
        )


def wilson_interval(wins: int, games: int, z: float = 1.959964) -> tuple[float, float]:
    """95 % Wilson interval for a binomial proportion: (p̂ + z²/2n ± z√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)."""
    if games == 0:
        return 0.0, 1.0
    p = wins / games
    denom = 1 + z * z / games
    centre = (p + z * z / (2 * games)) / denom
    half = z * np.sqrt(p * (1 - p) / games + z * z / (4 * games * games)) / denom
    return float(centre - half), float(centre + half)


def play_game(agent0, agent1, rng: np.random.Generator, record: bool = False):
    """One game, agent0 as player 0; returns (winner, points, history of (board, player, dice, index))."""
    agents = (agent0, agent1)
    board = initial_board()
    player, dice = opening_roll(rng)
    history = []
    while True:
        options = afterstates_fast(board, dice, player)
        k = agents[player](board, dice, player, options)
        if record:
            history.append((board, player, dice, k))
        board = options[k]
        winner, points = game_points(board)
        if winner is not None:
            return winner, points, history
        player, dice = 1 - player, roll(rng)


def evaluate(agent, opponent, games: int, seed: int, progress: bool = False) -> EvalResult:
    """``games`` games, the agent alternately player 0 and player 1; seeded (agents with ``reset``
    are reset from the seed too)."""
    rng = np.random.default_rng(seed)
    for i, a in enumerate((agent, opponent)):
        if hasattr(a, "reset"):
            a.reset(seed * 2 + i + 1)
    wins = gammons = backgammons = 0
    points = 0
    for g in tqdm(range(games), disable=not progress, desc="evaluate", unit="game"):
        seat = g % 2
        pair = (agent, opponent) if seat == 0 else (opponent, agent)
        winner, pts, _ = play_game(*pair, rng)
        if winner == seat:
            wins += 1
            points += pts
            gammons += pts >= 2
            backgammons += pts == 3
        else:
            points -= pts
    return EvalResult(games, wins, wins / games, wilson_interval(wins, games), points / games, gammons, backgammons)
