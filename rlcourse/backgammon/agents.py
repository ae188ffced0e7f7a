"""Players: random, a V-network (greedy over afterstates), Tesauro's pubeval, GNU Backgammon 0-ply.

An agent is a callable ``agent(board, dice, player, afterstates) -> index`` choosing one row of
``afterstates`` (the legal afterstates of (board, dice, player)). Agents with randomness have
``reset(seed)``, which :func:`rlcourse.backgammon.evaluate.evaluate` calls so results are seeded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .board import relative, to_gnubg
from .fast import encode_into, forward_into
from .vnet import VNet, choose_move

DATA = Path(__file__).resolve().parents[2] / "data"

#: gnubg's named 0-ply noise levels (the "noise" of its evaluation context).
GNUBG_LEVELS = {"beginner": 0.060, "casual": 0.050, "intermediate": 0.040, "advanced": 0.015, "expert": 0.0}


class RandomAgent:
    """Uniformly random legal move."""

    def __init__(self, seed: int = 0):
        self.reset(seed)

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, board, dice, player, afterstates) -> int:
        return int(self.rng.integers(len(afterstates)))


class NetAgent:
    """Greedy 1-ply play with a V-network: V(x(a), opponent to move), max for player 0, min for 1."""

    def __init__(self, net: VNet):
        self.net = net

    def values(self, afterstates: np.ndarray, player: int) -> np.ndarray:
        A = np.asarray(afterstates, dtype=np.int8)
        X = encode_into(A, 1 - player, np.empty((len(A), 198), dtype=np.float32))
        h = np.empty((len(A), self.net.n_hidden), dtype=np.float32)
        v = np.empty(len(A), dtype=np.float32)
        forward_into(self.net.theta, X, self.net.n_hidden, h, v)
        return v

    def __call__(self, board, dice, player, afterstates) -> int:
        return choose_move(self.values(afterstates, player), player)


def is_race(board: np.ndarray) -> bool:
    """No contact: every checker of player 0 (bar = 25) is below every checker of player 1 (bar = 0)."""
    b = np.asarray(board)
    return int(np.flatnonzero(b > 0).max(initial=-1)) < int(np.flatnonzero(b < 0).min(initial=26))


def pubeval_inputs(rel: np.ndarray) -> np.ndarray:
    """Tesauro's 122 pubeval inputs of afterstates in the mover's relative view (m, 26) -> (m, 122).

    For j = 1..24, n = men on the mover's point 25 − j: [n = −1, n = 1, n ≥ 2, n = 3, (n − 3)/2 if n ≥ 4];
    then opponent's bar / 2 and own men off / 15 (see data/pubeval_PROVENANCE.md)."""
    rel = np.asarray(rel, dtype=np.int64).reshape(-1, 26)
    n = rel[:, 24:0:-1]  # j = 1..24 -> point 25 - j
    x = np.zeros((rel.shape[0], 24, 5))
    x[..., 0] = n == -1
    x[..., 1] = n == 1
    x[..., 2] = n >= 2
    x[..., 3] = n == 3
    x[..., 4] = np.where(n >= 4, (n - 3) / 2.0, 0.0)
    own_on = np.where(rel > 0, rel, 0).sum(axis=1)
    return np.concatenate([x.reshape(-1, 120), (-rel[:, 0] / 2.0)[:, None], ((15 - own_on) / 15.0)[:, None]], axis=1)


class PubevalAgent:
    """Tesauro's public linear benchmark player (race weights when the position before the move
    has no contact, contact weights otherwise; bearing off the last checker is best)."""

    def __init__(self):
        self.w_race = np.loadtxt(DATA / "pubeval_race.txt")
        self.w_contact = np.loadtxt(DATA / "pubeval_contact.txt")

    def scores(self, board, player, afterstates) -> np.ndarray:
        rel = relative(np.asarray(afterstates), player)
        w = self.w_race if is_race(board) else self.w_contact
        s = pubeval_inputs(rel) @ w
        return np.where((rel > 0).any(axis=1), s, np.inf)

    def __call__(self, board, dice, player, afterstates) -> int:
        return int(np.argmax(self.scores(board, player, afterstates)))


class GnubgAgent:
    """GNU Backgammon at 0-ply (cubeless): the afterstate with the best gnubg equity for the mover.
    ``noise`` is gnubg's evaluation noise (deterministic per position): 0.06 beginner ... 0 expert."""

    def __init__(self, noise: float | str = 0.0):
        import gnubg

        self.noise = GNUBG_LEVELS[noise] if isinstance(noise, str) else float(noise)
        self._gnubg = gnubg
        self._ci = gnubg.cube_info()
        self._ec = gnubg.eval_context(0, 0, 1, 0, self.noise)

    def equities(self, player, afterstates) -> np.ndarray:
        ev = self._gnubg.evaluate
        return np.array(
            [
                -ev(to_gnubg(a, 1 - player), self._ci, self._ec)[5] if (relative(a, player) > 0).any() else np.inf
                for a in afterstates
            ]
        )

    def __call__(self, board, dice, player, afterstates) -> int:
        return int(np.argmax(self.equities(player, afterstates)))


def make_agent(spec, seed: int = 0):
    """An agent from a name: ``"random"``, ``"pubeval"``, ``"gnubg"`` / ``"gnubg:beginner"`` ...
    ``"gnubg:expert"`` (or ``"gnubg:0.02"``), a saved net ``"path/to/net.npz"``; agents pass through."""
    if callable(spec):
        return spec
    name, _, level = str(spec).partition(":")
    if name == "random":
        return RandomAgent(seed)
    if name == "pubeval":
        return PubevalAgent()
    if name == "gnubg":
        level = level or "expert"
        return GnubgAgent(level if level in GNUBG_LEVELS else float(level))
    if str(spec).endswith(".npz"):
        return NetAgent(VNet.load(spec))
    raise ValueError(f"unknown agent {spec!r}: random, pubeval, gnubg[:level], or a .npz net")
