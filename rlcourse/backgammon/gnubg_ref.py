"""GNU Backgammon (``gnubg`` on PyPI) as the independent referee of the rules.

``gnubg.find_best_moves(board, cubeinfo, evalcontext, dice)`` lists every legal move of the player on
roll, one per distinct resulting position, each as a flat tuple ``(from, to, from, to, ...)`` of
1-based points from the mover's side (25 = bar, 0 = off) with its 0-ply score (cubeless equity).

A quirk of gnubg 1.1.0a16's binding: it ends the tuple at the first bear-off, because the C code
stores "off" as -1, the same value as its terminator. Such a tuple ends with the origin of that
bear-off and loses any later checker moves. We rebuild the resulting position exactly whenever
nothing was lost (no bear-off, or the bear-off was the last die). Each remaining (cut) move is paired
with one of our afterstates that gnubg scores the same at 0-ply (``gnubg.evaluate`` of the resulting
position agrees with the move's score to ~3e-4) and that can follow the move's known prefix; the
pairing must be one-to-one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .board import flip, to_gnubg
from .rules import DICE_ROLLS, legal_afterstates, random_positions

SCORE_TOL = 2e-3  # gnubg's move score vs its evaluation of the resulting position (float32, caches)


def _gnubg():
    import gnubg  # a test dependency; imported lazily so the library works without it

    return gnubg


_CONTEXT: dict = {}


def _contexts(noise: float = 0.0):
    """gnubg's (cubeinfo, 0-ply cubeless deterministic evalcontext with ``noise``)."""
    if noise not in _CONTEXT:
        g = _gnubg()
        _CONTEXT[noise] = (g.cube_info(), g.eval_context(0, 0, 1, 0, float(noise)))
    return _CONTEXT[noise]


def gnubg_moves(state: tuple, dice: tuple[int, int], player: int) -> list[dict]:
    """gnubg's legal moves for ``player`` rolling ``dice`` (list of {"move": tuple, "score": float})."""
    ci, ec = _contexts()
    return _gnubg().find_best_moves(to_gnubg(np.asarray(state), player), ci, ec, tuple(dice))


def apply_gnubg_move(rel: tuple, move: tuple) -> tuple[tuple, int, bool]:
    """Play gnubg's move tuple on the mover's relative board.

    Returns (position, submoves played, truncated): a truncated tuple's last entry is the origin of
    a bear-off, after which gnubg's binding dropped the rest."""
    s = list(rel)
    for i in range(0, len(move) - 1, 2):
        src, dst = move[i], move[i + 1]
        s[src] -= 1
        if dst > 0:
            if s[dst] == -1:
                s[dst], s[0] = 1, s[0] - 1
            else:
                s[dst] += 1
    truncated = len(move) % 2 == 1
    if truncated:
        s[move[-1]] -= 1  # that checker was borne off
    return tuple(s), (len(move) + 1) // 2, truncated


def gnubg_score(after: tuple, player: int) -> float:
    """gnubg's 0-ply cubeless equity of afterstate ``after`` for ``player`` who just moved."""
    ci, ec = _contexts()
    return -float(_gnubg().evaluate(to_gnubg(np.asarray(after), 1 - player), ci, ec)[5])


@dataclass
class Comparison:
    """Outcome of comparing our afterstates with gnubg's moves for one (position, dice, player)."""

    ok: bool
    n_ours: int
    n_gnubg: int
    exact: int = 0  # gnubg moves rebuilt exactly and found among ours
    by_score: int = 0  # truncated bear-off moves matched by score
    detail: str = ""


def compare(state: tuple, dice: tuple[int, int], player: int, ours=None, moves=None) -> Comparison:
    """Do our afterstates (``ours``, default: the library's) equal the set of positions gnubg's
    ``moves`` (default: asked now) lead to?"""
    ours = set(legal_afterstates(state, dice, player) if ours is None else ours)
    moves = gnubg_moves(state, dice, player) if moves is None else moves
    if not moves:  # gnubg lists no move when none is legal
        ok = ours == {state}
        return Comparison(ok, len(ours), 0, detail="" if ok else "gnubg: no legal move")
    rel = state if player == 0 else flip(state)
    depth = (
        max(n for _, n, t in (apply_gnubg_move(rel, m["move"]) for m in moves) if not t)
        if any(len(m["move"]) % 2 == 0 for m in moves)
        else None
    )
    exact, pending = set(), []
    for m in moves:
        pos, n, truncated = apply_gnubg_move(rel, m["move"])
        if not truncated or n == depth:  # complete, or the bear-off was the last die: nothing lost
            exact.add(pos if player == 0 else flip(pos))
        else:
            pending.append((m["score"], pos, _remaining_pips(dice, n, depth)))
    if len(exact) + len(pending) != len(moves) or not exact <= ours:
        return Comparison(False, len(ours), len(moves), detail=f"gnubg positions not ours: {sorted(exact - ours)[:3]}")
    rest = ours - exact
    if len(rest) != len(pending):
        return Comparison(
            False, len(ours), len(moves), detail=f"{len(rest)} of ours vs {len(pending)} truncated gnubg moves"
        )
    # each truncated gnubg move must pair with one of ours: same 0-ply score, and reachable from
    # the move's known prefix by further moves of the mover's checkers
    mine = [(gnubg_score(a, player), a if player == 0 else flip(a)) for a in rest]
    fits = [
        [abs(ms - ts) <= SCORE_TOL and _follows(prefix, after, pips) for ms, after in mine]
        for ts, prefix, pips in pending
    ]
    ok = _perfect_matching(fits)
    return Comparison(
        ok,
        len(ours),
        len(moves),
        len(exact),
        len(pending),
        ""
        if ok
        else f"truncated moves unmatched: gnubg {sorted(t for t, _, _ in pending)} "
        f"vs ours {sorted(m for m, _ in mine)}",
    )


def _remaining_pips(dice: tuple[int, int], played: int, depth: int | None) -> tuple[int, int]:
    """Bounds (fewest, most) on the pips the dice not shown in a cut tuple can still move: each die
    moves a checker its number, or less when it bears off from a lower point (but at least 1)."""
    d1, d2 = max(dice), min(dice)
    if d1 == d2:
        most = (depth if depth is not None else 4) - played
        return (most if depth is not None else 0), most * d1
    if played >= 2:
        return 0, 0
    return (1 if depth == 2 else 0), d1  # the one die left: either of the two


def _pips(rel) -> int:
    return int((np.maximum(np.asarray(rel)[1:26], 0) * np.arange(1, 26)).sum())


def _follows(prefix: tuple, after: tuple, pips: tuple[int, int] = (0, 10**6)) -> bool:
    """Necessary condition for ``after`` to follow ``prefix`` (both relative) by more moves of the
    mover: for every point q, no more own checkers on points >= q (they only move down or off);
    the pips moved lie within the bounds the remaining dice allow; the opponent's checkers only
    leave points for the bar (hits)."""
    moved = _pips(prefix) - _pips(after)
    if not pips[0] <= moved <= pips[1]:
        return False
    p, a = np.asarray(prefix), np.asarray(after)
    own = np.cumsum(np.maximum(a[:0:-1], 0)) <= np.cumsum(np.maximum(p[:0:-1], 0))
    opp_points = np.maximum(-a[1:25], 0) <= np.maximum(-p[1:25], 0)
    same_total = np.minimum(a, 0).sum() == np.minimum(p, 0).sum()
    return bool(own.all() and opp_points.all() and same_total)


def _perfect_matching(fits: list[list[bool]]) -> bool:
    """Whether rows and columns of the square 0/1 matrix ``fits`` pair up (Kuhn's augmenting paths)."""
    n = len(fits)
    owner = [-1] * n

    def augment(r: int, seen: list[bool]) -> bool:
        for c in range(n):
            if fits[r][c] and not seen[c]:
                seen[c] = True
                if owner[c] < 0 or augment(owner[c], seen):
                    owner[c] = r
                    return True
        return False

    return all(augment(r, [False] * n) for r in range(n))


@dataclass
class Verification:
    pairs: int = 0
    mismatches: int = 0
    exact: int = 0
    by_score: int = 0
    bar_pairs: int = 0
    bearoff_pairs: int = 0
    examples: list = field(default_factory=list)
    gnubg_seconds: float = 0.0  # time inside gnubg.find_best_moves (generation + 0-ply scoring)


def verify(n_positions: int, seed: int, progress: bool = False) -> Verification:
    """Compare with gnubg on ``n_positions`` random-play positions × all 21 rolls."""
    from tqdm.auto import tqdm

    rng = np.random.default_rng(seed)
    out = Verification()
    g = _gnubg()
    ci, ec = _contexts()
    for state, player in tqdm(random_positions(n_positions, rng), disable=not progress):
        rel = state if player == 0 else flip(state)
        on_bar, bearing = rel[25] > 0, all(x <= 0 for x in rel[7:26])
        gboard = to_gnubg(np.asarray(state), player)
        for dice in DICE_ROLLS:
            t0 = time.perf_counter()
            moves = g.find_best_moves(gboard, ci, ec, dice)
            out.gnubg_seconds += time.perf_counter() - t0
            c = compare(state, dice, player, moves=moves)
            out.pairs += 1
            out.bar_pairs += on_bar
            out.bearoff_pairs += bearing
            out.exact += c.exact
            out.by_score += c.by_score
            if not c.ok:
                out.mismatches += 1
                if len(out.examples) < 5:
                    out.examples.append((state, player, dice, c.detail))
    return out
