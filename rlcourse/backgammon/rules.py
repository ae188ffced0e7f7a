"""Legal afterstates and game end, for the board of :mod:`rlcourse.backgammon.board`.

A move is identified with its **afterstate**, the position once all dice are played; different
orders of the same checkers give the same afterstate and count once. Rules implemented:

* a checker on the bar must enter first (into the opponent's home board, on point 25 - d);
* a checker may land on an empty point, an own point or a blot (a single opposing checker,
  which is hit and goes to the opponent's bar), never on two or more opposing checkers;
* both dice must be played if possible; if only one can be played, the higher one if possible;
* doubles are played four times (as many as possible);
* bearing off only when all 15 checkers are in the home board, with the exact number, or with a
  higher number from the highest occupied point;
* no legal move: the afterstate is the position itself (the turn passes).

The generator works in the mover's relative view (tuples, own checkers positive moving down) and
memoises whole (position, roll) answers, which repeat in openings and bear-offs.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .board import BAR, CHECKERS, flip

#: The 21 distinct rolls (d1 >= d2) and their probabilities (1/36 for doubles, 2/36 otherwise).
DICE_ROLLS: tuple[tuple[int, int], ...] = tuple((a, b) for a in range(1, 7) for b in range(1, a + 1))
DICE_PROBS: np.ndarray = np.array([1 / 36 if a == b else 2 / 36 for a, b in DICE_ROLLS])


def _step(s: tuple, src: int, dst: int) -> tuple:
    """Move one own checker src -> dst (dst 0 = borne off); a blot on dst goes to the opponent's bar."""
    b = list(s)
    b[src] -= 1
    if dst > 0:
        if b[dst] == -1:  # hit
            b[dst] = 1
            b[0] -= 1
        else:
            b[dst] += 1
    return tuple(b)


def _single_moves(s: tuple, d: int) -> list[tuple]:
    """Every position after the mover plays one checker ``d`` pips (relative view)."""
    if s[BAR] > 0:  # enter from the bar before anything else
        dst = BAR - d
        return [_step(s, BAR, dst)] if s[dst] >= -1 else []
    hi = 24  # the mover's highest occupied point
    while hi > 0 and s[hi] <= 0:
        hi -= 1
    bearing_off = hi <= 6
    out = []
    for src in range(hi, 0, -1):
        if s[src] <= 0:
            continue
        dst = src - d
        if dst >= 1:
            if s[dst] >= -1:
                out.append(_step(s, src, dst))
        elif bearing_off and (dst == 0 or src == hi):
            out.append(_step(s, src, 0))
    return out


def _play(starts: set, dice: tuple[int, ...]) -> set:
    """Play the dice in the given order, keeping the positions reached after each die."""
    level = starts
    for d in dice:
        nxt = set()
        for s in level:
            nxt.update(_single_moves(s, d))
        if not nxt:
            return set()
        level = nxt
    return level


@lru_cache(maxsize=1 << 12)  # ~4k (position, roll) answers: openings and bear-offs repeat
def afterstates_relative(s: tuple, d1: int, d2: int) -> tuple[tuple, ...]:
    """Distinct legal afterstates of the mover in relative view ``s`` (tuple of 26) for roll (d1, d2)."""
    start = {s}
    if d1 == d2:  # doubles: as many of the four as possible
        for n in (4, 3, 2, 1):
            level = _play(start, (d1,) * n)
            if level:
                return tuple(sorted(level))
        return (s,)
    both = _play(start, (d1, d2)) | _play(start, (d2, d1))
    if both:
        return tuple(sorted(both))
    for d in (max(d1, d2), min(d1, d2)):  # only one die playable: the higher if possible
        one = _play(start, (d,))
        if one:
            return tuple(sorted(one))
    return (s,)


def legal_afterstates(state: tuple, dice: tuple[int, int], player: int) -> tuple[tuple, ...]:
    """Afterstates (absolute tuples of 26) for ``player`` rolling ``dice`` in ``state`` (absolute tuple)."""
    d1, d2 = max(dice), min(dice)
    if player == 0:
        return afterstates_relative(state, d1, d2)
    return tuple(flip(a) for a in afterstates_relative(flip(state), d1, d2))


def afterstates(board: np.ndarray, dice: tuple[int, int], player: int) -> np.ndarray:
    """Legal afterstates for (board, dice, player) as an ``(n, 26)`` int8 array, duplicates removed."""
    state = tuple(int(x) for x in np.asarray(board))
    return np.array(legal_afterstates(state, dice, player), dtype=np.int8)


def winner(board) -> int | None:
    """0 or 1 once that player has borne off all 15 checkers, else None."""
    b = np.asarray(board)
    if not (b > 0).any():
        return 0
    if not (b < 0).any():
        return 1
    return None


def game_points(board) -> tuple[int | None, int]:
    """(winner, points): 1 single, 2 gammon (loser bore off none), 3 backgammon (and loser still
    has a checker on the bar or in the winner's home board); (None, 0) while the game goes on."""
    b = np.asarray(board)
    w = winner(b)
    if w is None:
        return None, 0
    rel = b if w == 0 else -b[::-1]  # winner's view: loser's checkers are negative
    loser_left = int(-rel[rel < 0].sum())
    if loser_left < CHECKERS:
        return w, 1
    if rel[0] < 0 or (rel[1:7] < 0).any():  # loser on the bar or in the winner's home board
        return w, 3
    return w, 2


def roll(rng: np.random.Generator) -> tuple[int, int]:
    """Two dice."""
    d = rng.integers(1, 7, size=2)
    return int(d[0]), int(d[1])


def opening_roll(rng: np.random.Generator) -> tuple[int, tuple[int, int]]:
    """Each player throws one die, again on a tie; the higher die moves first with both dice."""
    while True:
        a, b = roll(rng)
        if a != b:
            return (0 if a > b else 1), (a, b)


def random_positions(n: int, rng: np.random.Generator) -> list[tuple[tuple, int]]:
    """``n`` (state, player to move) pairs from random self-play games (every position of each game,
    so early, contact, bar and bear-off positions all appear), as absolute tuples."""
    from .board import initial_board

    out: list[tuple[tuple, int]] = []
    while len(out) < n:
        state = tuple(int(x) for x in initial_board())
        player, dice = opening_roll(rng)
        while True:
            out.append((state, player))
            options = legal_afterstates(state, dice, player)
            state = options[rng.integers(len(options))]
            if winner(state) is not None:
                break
            player, dice = 1 - player, roll(rng)
    return out[:n]
