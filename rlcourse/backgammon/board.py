"""The backgammon board: one numpy vector of 26 signed checker counts.

Representation (absolute, seen from player 0's side; ``dtype=int8``, shape ``(26,)``)::

    board[1..24]  point p: +n = n checkers of player 0, -n = n checkers of player 1
    board[25]     player 0's bar (>= 0)   -- player 0 enters from "point 25"
    board[0]      player 1's bar (<= 0)   -- player 1 enters from "point 0"

Player 0 moves 24 -> 1 and bears off below point 1 (home board 1-6); player 1 moves 1 -> 24 and
bears off above point 24 (home board 19-24). Borne-off checkers are implicit:
``off_0 = 15 - (checkers of player 0 on the board)``, likewise for player 1.

Flipping the board, ``relative(board, 1) = -board[::-1]``, shows it from player 1's side in the same
form (own checkers positive, moving down, own bar at index 25). The rules are written once, for the
player on roll in this relative view.

GNU Backgammon's board (``gnubg`` on PyPI) is a pair of lists of 25 ints ``(opponent, on_roll)``,
each seen from its own side: index i = that player's point i+1, index 24 = its bar.
"""

from __future__ import annotations

import numpy as np

CHECKERS = 15
BAR = 25  # the mover's bar in the relative view
OPP_BAR = 0  # the opponent's bar in the relative view (stored negative)

# Player 0's starting position: 2 on the 24 point, 5 on 13, 3 on 8, 5 on 6 (and the mirror for player 1).
_START = {24: 2, 13: 5, 8: 3, 6: 5}


def initial_board() -> np.ndarray:
    """The starting position."""
    board = np.zeros(26, dtype=np.int8)
    for point, n in _START.items():
        board[point] = n
        board[25 - point] = -n
    return board


def make_board(player0: dict[int, int], player1: dict[int, int], bar0: int = 0, bar1: int = 0) -> np.ndarray:
    """A board from {point: n} for each player (absolute points, player 0's numbering); the checkers not
    placed are borne off."""
    b = np.zeros(26, dtype=np.int8)
    for p, n in player0.items():
        b[p] = n
    for p, n in player1.items():
        b[p] = -n
    b[25], b[0] = bar0, -bar1
    return b


def relative(board: np.ndarray, player: int) -> np.ndarray:
    """The board seen by ``player``: own checkers positive, moving towards index 0 (an involution)."""
    board = np.asarray(board)
    return board.copy() if player == 0 else -board[..., ::-1]


def flip(state: tuple) -> tuple:
    """:func:`relative` for a board held as a tuple (the hot path of the rules)."""
    return tuple(-x for x in reversed(state))


def checkers_on_board(board: np.ndarray) -> tuple[int, int]:
    """Checkers of player 0 and player 1 still in play (points and bar)."""
    b = np.asarray(board, dtype=np.int64)
    return int(b[b > 0].sum()), int(-b[b < 0].sum())


def borne_off(board: np.ndarray) -> tuple[int, int]:
    """Checkers borne off by player 0 and by player 1: 15 minus those still in play."""
    n0, n1 = checkers_on_board(board)
    return CHECKERS - n0, CHECKERS - n1


def pip_count(board: np.ndarray) -> tuple[int, int]:
    """Pips each player needs to bear everything off: Σ n_p · p from each player's own side."""
    b = np.asarray(board, dtype=np.int64)
    idx = np.arange(26)
    return int((np.maximum(b, 0) * idx).sum()), int((np.maximum(-b, 0) * (25 - idx)).sum())


def is_valid(board: np.ndarray) -> bool:
    """26 counts, bars signed correctly, at most 15 checkers per player."""
    b = np.asarray(board)
    if b.shape != (26,) or b[25] < 0 or b[0] > 0:
        return False
    n0, n1 = checkers_on_board(b)
    return n0 <= CHECKERS and n1 <= CHECKERS


def to_gnubg(board: np.ndarray, player: int) -> tuple[list[int], list[int]]:
    """GNU Backgammon's board for ``player`` on roll: ``(opponent, on_roll)``, 25 ints each, own side."""
    rel = relative(board, player).astype(int)
    on_roll = [max(int(x), 0) for x in rel[1:25]] + [int(rel[BAR])]
    opponent = [max(int(-x), 0) for x in rel[24:0:-1]] + [int(-rel[OPP_BAR])]
    return opponent, on_roll


def from_gnubg(gnubg_board, player: int) -> np.ndarray:
    """Inverse of :func:`to_gnubg`: the absolute board from gnubg's ``(opponent, on_roll)`` pair."""
    opponent, on_roll = (np.asarray(side, dtype=np.int8) for side in gnubg_board)
    rel = np.zeros(26, dtype=np.int8)
    rel[1:25] = on_roll[:24]
    rel[BAR] = on_roll[24]
    rel[24:0:-1] -= opponent[:24]
    rel[OPP_BAR] = -opponent[24]
    return relative(rel, player)


def render(board: np.ndarray) -> str:
    """A compact text drawing: points 13-24 on top, 12-1 below; X = player 0, O = player 1."""
    b = np.asarray(board, dtype=int)

    def cell(p: int) -> str:
        n = b[p]
        return " . " if n == 0 else f"{abs(n):2d}{'X' if n > 0 else 'O'}"

    off0, off1 = borne_off(b)
    top = "".join(cell(p) for p in range(13, 25))
    bottom = "".join(cell(p) for p in range(12, 0, -1))
    return (
        " "
        + "".join(f"{p:3d}" for p in range(13, 25))
        + "\n "
        + top
        + f"   bar O:{-b[0]}  off O:{off1}\n "
        + bottom
        + f"   bar X:{b[25]}  off X:{off0}\n "
        + "".join(f"{p:3d}" for p in range(12, 0, -1))
    )
