"""The learning check of ex3 q5: self-play TD(λ) in the checker's process, the student's four functions
called over the wire.

Everything that decides the points runs here, in the checker: the games (board, dice, legal
afterstates), the network's parameters θ and the traces e (float32, laid out as
:class:`~rlcourse.backgammon.vnet.VNet`), V and ∇V (the library's forward pass and backpropagation),
the evaluation against :class:`~rlcourse.backgammon.agents.RandomAgent`, the threshold and the verdict.
The student's process only answers one call a move (:class:`StudentPieces`), the mechanical probe
:func:`td_gammon_move`: ``td_delta`` of the move just made, ``td_lambda_update`` with that δ (θ, e and
∇V(s) sent from here), ``encode`` of each afterstate of the next move, and ``choose_move`` over their
values under the new θ. One round trip is the least a move can cost: the next afterstates depend on the
choice, the choice on θ after the update.

Each value that comes back is compared with the reference on the same input (:func:`play_game`; V is
recomputed here, the choice must be greedy for it), so the net is trained by the student's values, and a
wrong one ends the check with a :class:`Disagreement` naming the function, the input, what was expected and
what came back. The comparisons of a move's answer run while the student's process computes the next move
(:meth:`~rlcourse.grading.sandbox.StudentProcess.run_overlapped`): the two processes use two cores.

One move, with s the position before it and s' the chosen afterstate (on-line TD(λ), Tesauro 1995)::

    k = choose_move(V(x(a) for each afterstate a), player)     player 0 max, player 1 min
    δ = z − V(s) if s' ends the game (z = 1 if player 0 won), else V(s') − V(s)
    e ← γλ e + ∇V(s);   θ ← θ + α δ e                          (e = 0 at the start of each game)
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from .agents import NetAgent, RandomAgent
from .board import initial_board
from .encoding import N_INPUTS
from .evaluate import EvalResult, evaluate
from .fast import afterstates_fast, encode_into, forward_into
from .rules import opening_roll
from .vnet import VNet, choose_move, td_delta, td_lambda_update


@dataclass(frozen=True)
class Config:
    """The trained net and the schedule of q5.

    Measured with the reference functions (:class:`LocalPieces`, this loop), seeds s = net_seed = train_seed:
    the win rate against random first reaches 90 % after 1400, 1200, 1200, 1500, 1100, 1200 games (s = 0-5),
    evaluated every 100 games; before that it hovers around 40-75 % from game 600 on. A 198-10-1 net with
    α = 0.3, λ = 0.5 needed the fewest games of those tried (with the library's train_self_play, 2-3 seeds:
    198-40-1, α = 0.1, λ = 0.7, the lecture's: 1900-2500; α = 0.3: 1500-1700; λ = 0.9: over 3000; larger
    initial weights: slower). A game is about 57 moves, each one round trip to the student's process with
    about 22 calls of its encode (1 % of them repeat an earlier board: not worth a cache), so the number of
    games is the time of q5 (seeds 6-10 were no quicker: 90 % at 1100 to over 1500 games). The check uses
    seed 4, the quickest, evaluated every 50 games (it passes at 1050): functions that pass follow the reference's
    values up to float rounding (each is compared with it), so they need what the reference needs, and
    ``max_games`` leaves room above the slowest seed for a trajectory that rounding sends elsewhere."""

    n_hidden: int = 10
    alpha: float = 0.3
    lam: float = 0.5
    gamma: float = 1.0
    net_seed: int = 4  # initial weights, VNet(n_hidden, net_seed): the quickest of seeds 0-5 (1100 games)
    train_seed: int = 4  # dice of self-play game g: default_rng(train_seed * 100_003 + g)
    chunk: int = 50  # games between evaluations (seed 4: 86.5 % at 1000 games, 93 % at 1050)
    first_evaluation: int = 1000  # no evaluation before (the reference: 90 % at 1100 games at the earliest)
    max_games: int = 2500  # the reference: 1500 at the latest
    eval_games: int = 400  # against RandomAgent, half as player 0 and half as player 1
    eval_seed: int = 2026
    threshold: float = 0.90  # win rate (400 games: 95 % interval about ±3 points)
    time_budget: float = 840.0  # s of training before the check gives up (q5's time_limit is 900 s)


CONFIG = Config()
REFERENCE_GAMES = "1100-1500"  # games the reference needs to reach the threshold, seeds 0-5 (Config's docstring)


class Disagreement(Exception):
    """A value returned by a student's function differs from the reference on the same input."""

    def __init__(self, function: str, call: str, expected: Any, got: Any, where: str):
        super().__init__(f"{function} on {call} ({where}): expected {expected!r}, got {got!r}")
        self.function, self.call, self.expected, self.got, self.where = function, call, expected, got, where


# ---------------------------------------------------------------- the student's side (mechanical probe)


def td_gammon_move(
    encode: Callable,
    td_delta: Callable,
    td_lambda_update: Callable,
    choose_move: Callable,
    params: list,
    td: dict | None,
    boards: np.ndarray,
    players: list,
    mover: int,
) -> dict:
    """The student's calls of one move, chained in the student's process (one round trip a move):

    1. for the move just made (``td``; ``None`` at the start of a game)
       ``delta = td_delta(v, v_next, outcome, terminated)`` and
       ``params = td_lambda_update(params, traces, grads, delta, alpha, gamma, lam)[0]``;
    2. ``encode(board, player)`` for each row of ``boards``;
    3. when ``mover`` is not None, ``choose_move(V, mover)`` over the values V of the afterstates (the rows
       of ``boards`` whose player is ``1 - mover``) under the new ``params``: V(x) = σ(w₂·σ(W₁x + b₁) + b₂).

    Returns the raw return values (the encodings stacked into one array when they are arrays of one shape, as
    float32 when they are floats: the checker compares them in float32).
    Nothing here is trusted: the checker compares δ, the update and the encodings with the reference,
    recomputes V itself and accepts the choice only if it is greedy for those V."""
    delta = update = choice = None
    if td is not None:
        delta = td_delta(td["v"], td["v_next"], td["outcome"], td["terminated"])
        update = td_lambda_update(params, td["traces"], td["grads"], delta, td["alpha"], td["gamma"], td["lam"])
    encodings = [encode(board, player) for board, player in zip(boards, players)]
    if encodings and all(type(x) is np.ndarray and x.shape == encodings[0].shape for x in encodings):
        encodings = np.stack(encodings)
        if encodings.dtype.kind == "f":  # the checker compares float32 (half the bytes through the pipe)
            encodings = encodings.astype(np.float32)
    if mover is not None:
        values = _values(update if td is not None else (params,), encodings, np.asarray(players) == 1 - mover)
        if values is not None:
            choice = choose_move(values, mover)
    return {"delta": delta, "update": update, "encodings": encodings, "choice": choice}


def _values(update: Any, encodings: Any, rows: np.ndarray) -> np.ndarray | None:
    """V of ``encodings[rows]`` under ``update[0]`` = [W1, b1, w2, b2], float32; None if they do not fit
    (the checker then says which of the student's values was wrong)."""
    try:
        net = SimpleNamespace(params=[np.asarray(p, dtype=np.float32) for p in update[0]])
        return VNet.forward(net, np.asarray(encodings, dtype=np.float32)[rows])[1]
    except Exception:
        return None


def encode_call(encode: Callable, board: np.ndarray, player: int) -> dict:
    """``encode(board, player)`` in the student's process: its raw return value and the board as the call
    left it (the wire sends copies, so only here can an encode that writes into its board be seen)."""
    return {"x": encode(board, player), "board": board}


class StudentPieces:
    """The student's four functions over the wire: one :func:`td_gammon_move` a move."""

    def __init__(self, student):
        from rlcourse.grading.wire import student_ref

        self.student = student
        self.refs = [student_ref(name) for name in ("encode", "td_delta", "td_lambda_update", "choose_move")]

    def move(self, *args, meanwhile: Callable[[], None] = lambda: None) -> dict:
        return self.student.run_overlapped(meanwhile, "rlcourse.backgammon.check:td_gammon_move", *self.refs, *args)


class LocalPieces:
    """The same calls in this process (tests, measurements); the library's references by default."""

    def __init__(
        self,
        encode: Callable | None = None,
        td_delta: Callable = td_delta,
        td_lambda_update: Callable = td_lambda_update,
        choose_move: Callable = choose_move,
    ):
        self.functions = (encode or _reference_encode, td_delta, td_lambda_update, choose_move)

    def move(self, *args, meanwhile: Callable[[], None] = lambda: None) -> dict:
        meanwhile()
        return td_gammon_move(*self.functions, *args)


def _reference_encode(board: np.ndarray, player: int) -> np.ndarray:
    return encode_into(np.asarray(board, dtype=np.int8)[None], player, np.empty((1, N_INPUTS), np.float32))[0]


# ---------------------------------------------------------------- the checker's side


def _encodings(boards: np.ndarray, players: list) -> np.ndarray:
    """The reference encodings (compiled) of ``boards`` (n, 26), each with its player to move."""
    out = np.empty((len(boards), N_INPUTS), dtype=np.float32)
    players = np.asarray(players, dtype=np.int64)
    for player in (0, 1):
        rows = players == player
        if rows.all():
            return encode_into(boards, player, out)
        if rows.any():
            out[rows] = encode_into(boards[rows], player, np.empty((int(rows.sum()), N_INPUTS), np.float32))
    return out


def _forward(net: VNet, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hidden activations (n, H) and values (n,) of encodings X (n, 198): ``net.forward``, compiled."""
    h = np.empty((X.shape[0], net.n_hidden), dtype=np.float32)
    v = np.empty(X.shape[0], dtype=np.float32)
    forward_into(net.theta, X, net.n_hidden, h, v)
    return h, v


def _shaped_like(flat: np.ndarray, arrays: list[np.ndarray]) -> list[np.ndarray]:
    """``flat`` cut into arrays shaped like ``arrays`` (the layout of ``VNet.params``)."""
    ends = np.cumsum([a.size for a in arrays])[:-1]
    return [part.reshape(a.shape) for part, a in zip(np.split(flat, ends), arrays)]


def _as_number(got: Any) -> float | None:
    """A real number from the wire (a numpy scalar arrives as a 0-d array), else None."""
    if isinstance(got, np.ndarray) and got.size == 1 and got.dtype.kind in "iuf":
        got = got.reshape(())[()]
    if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, float, np.integer, np.floating)):
        return None
    return float(got)


def as_index(got: Any) -> int | None:
    """An integer index from the wire, else None (a float such as 0.0 is not an index)."""
    if isinstance(got, np.ndarray) and got.size == 1 and got.ndim <= 1 and got.dtype.kind in "iu":
        return int(got.reshape(()))
    if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, np.integer)):
        return None
    return int(got)


def _as_arrays(got: Any, like: list[np.ndarray]) -> list[np.ndarray] | None:
    """A list of float arrays shaped like ``like``, else None."""
    if not isinstance(got, (list, tuple)) or len(got) != len(like):
        return None
    out = []
    for g, w in zip(got, like):
        if not isinstance(g, np.ndarray) or g.shape != w.shape or g.dtype.kind not in "iuf":
            return None
        out.append(g.astype(np.float32))
    return out


def _close(got: np.ndarray, want: np.ndarray) -> bool:
    """|got − want| <= 1e-6 + 1e-5 |want| everywhere (float32 against float64 arithmetic), no nan or inf."""
    return bool((np.abs(got - want) <= 1e-6 + 1e-5 * np.abs(want)).all())


def _as_encodings(got: Any, n: int) -> np.ndarray | None:
    """The student's encodings as float32 (n, 198) if they have that shape, else None."""
    if isinstance(got, np.ndarray) and got.shape == (n, N_INPUTS) and got.dtype.kind in "iuf":
        return got.astype(np.float32)
    return None


def _checked_encodings(got: Any, boards: np.ndarray, players: list, where: str) -> np.ndarray:
    """The student's encodings of ``boards`` as float32 (n, 198), each compared with the reference."""
    want = _encodings(boards, players)
    X = _as_encodings(got, len(want))
    if X is not None:
        if _close(X, want):
            return X
        i = int(np.flatnonzero(~(np.abs(X - want) <= 1e-6 + 1e-5 * np.abs(want)).all(axis=1))[0])
        mine = got[i]
    else:
        rows = list(got) if isinstance(got, (list, np.ndarray)) and len(got) == len(want) else None
        bad = (
            []
            if rows is None
            else [
                i
                for i, x in enumerate(rows)
                if not (isinstance(x, np.ndarray) and x.shape == (N_INPUTS,) and x.dtype.kind in "iuf")
            ]
        )
        i = bad[0] if bad else 0
        mine = got if rows is None else rows[i]
    raise Disagreement("encode", f"encode({boards[i].tolist()}, player={players[i]})", want[i], mine, where)


def _checked_choice(got: Any, values: np.ndarray, player: int, where: str) -> int:
    """The student's choice, if greedy for the checker's ``values`` (a tie within float32 rounding, 1e-6,
    between the student's process and this one may go either way)."""
    want = choose_move(values, player)
    k = as_index(got)
    if k is None or not 0 <= k < len(values) or abs(float(values[k]) - float(values[want])) > 1e-6:
        raise Disagreement(
            "choose_move",
            f"choose_move({np.round(values.astype(float), 4).tolist()}, player={player})",
            want,
            got,
            where,
        )
    return k


def _checked_td(got: dict, params: list, td: dict, where: str) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The student's δ and (new_params, new_traces), each compared with the reference on the same input."""
    args = (td["v"], td["v_next"], td["outcome"], td["terminated"])
    want_delta = td_delta(*args)
    delta = _as_number(got["delta"])
    if delta is None or not np.isclose(delta, want_delta, rtol=1e-5, atol=1e-6):
        raise Disagreement(
            "td_delta", "td_delta({:.6g}, {:.6g}, {}, {})".format(*args), want_delta, got["delta"], where
        )
    want_p, want_e = td_lambda_update(
        params, td["traces"], td["grads"], want_delta, td["alpha"], td["gamma"], td["lam"]
    )
    call = (
        f"td_lambda_update(params, traces, grads, delta={want_delta:.6g}, alpha={td['alpha']}, "
        f"gamma={td['gamma']}, lam={td['lam']}) with the net's arrays of shapes "
        f"{[p.shape for p in params]}"
    )
    update = got["update"]
    pair = update if isinstance(update, (list, tuple)) and len(update) == 2 else (None, None)
    params, traces = _as_arrays(pair[0], want_p), _as_arrays(pair[1], want_e)
    for name, mine, want in (("new_params", params, want_p), ("new_traces", traces, want_e)):
        if mine is None or not _close(
            np.concatenate([g.ravel() for g in mine]), np.concatenate([w.ravel() for w in want])
        ):
            raise Disagreement("td_lambda_update", call, name, update, where)
    return params, traces


class _Pending:
    """The comparisons of an answer with the reference, done while the student's process computes the next
    move (:meth:`StudentPieces.move`'s ``meanwhile``): the loop goes on with the answer's values at once, and a
    wrong one still ends the check at the move that returned it, before any verdict."""

    def __init__(self) -> None:
        self.checks: list[Callable[[], Any]] = []

    def add(self, check: Callable[[], Any]) -> None:
        self.checks.append(check)

    def settle(self) -> None:
        checks, self.checks = self.checks, []
        for check in checks:
            check()


def _td_update(got: dict, params: list, td: dict, where: str, pending: _Pending) -> tuple[list, list]:
    """The student's (new_params, new_traces) as float32 arrays, their comparison with the reference pending;
    malformed ones are judged at once."""
    update = got["update"]
    pair = update if isinstance(update, (list, tuple)) and len(update) == 2 else (None, None)
    new = _as_arrays(pair[0], params), _as_arrays(pair[1], td["traces"])
    if new[0] is None or new[1] is None:
        _checked_td(got, params, td, where)
    pending.add(lambda: _checked_td(got, params, td, where))
    return new


def play_game(pieces, net: VNet, rng: np.random.Generator, cfg: Config = CONFIG, where: str = "") -> tuple[int, int]:
    """One self-play game driven by ``pieces``, ``net.theta`` updated after every move; returns (winner, plies).

    The dice follow :func:`rlcourse.backgammon.train.train_self_play` (the same ``rng`` calls), and so does
    the order of the computations: V(s') is the value computed for the move choice, before this move's update.
    Each answer is compared with the reference while the student's process computes the next move; a value
    used before its comparison can only have led to a later disagreement, so that one settles first."""
    state = initial_board()
    player, dice = opening_roll(rng)
    rolls = rng.integers(1, 7, size=(512, 2))
    traces = [np.zeros_like(p) for p in net.params]
    A = afterstates_fast(state, dice, player)
    boards, players = np.concatenate([state[None].astype(np.int8), A]), [player] + [1 - player] * len(A)
    got = pieces.move([p.copy() for p in net.params], None, boards, players, player)
    X = _checked_encodings(got["encodings"], boards, players, f"{where}, the start")
    h, v = _forward(net, X[:1])
    x, h, v, X = X[0], h[0], float(v[0]), X[1:]
    pending = _Pending()
    for ply in range(100000):
        at = f"{where}, move {ply + 1}"
        Hs, V = _forward(net, X)
        try:
            k = _checked_choice(got["choice"], V, player, at)
        except Disagreement:
            pending.settle()
            raise
        nxt = A[k]
        done_0, done_1 = nxt.max() <= 0, nxt.min() >= 0
        terminated = bool(done_0 or done_1)
        td = {
            "v": v,
            "v_next": float(V[k]),
            "outcome": 1.0 if done_0 else 0.0,
            "terminated": terminated,
            "traces": traces,
            "grads": _shaped_like(net.grad_from(x, h, v), net.params),
            "alpha": cfg.alpha,
            "gamma": cfg.gamma,
            "lam": cfg.lam,
        }
        params = [p.copy() for p in net.params]
        boards, players, mover = np.empty((0, 26), dtype=np.int8), [], None
        if not terminated:
            state, player = nxt, 1 - player
            dice = (int(rolls[ply % 512, 0]), int(rolls[ply % 512, 1]))
            A = afterstates_fast(state, dice, player)
            boards, players, mover = A, [1 - player] * len(A), player
        got = pieces.move(params, td, boards, players, mover, meanwhile=pending.settle)
        net.params, traces = _td_update(got, params, td, at, pending)
        if terminated:
            pending.settle()
            return (0 if done_0 else 1), ply + 1
        x, h, v = X[k], Hs[k], float(V[k])
        X = _as_encodings(got["encodings"], len(boards))
        if X is None:
            pending.settle()
            _checked_encodings(got["encodings"], boards, players, at)
        pending.add(
            lambda got=got, boards=boards, players=players, at=at: _checked_encodings(
                got["encodings"], boards, players, at
            )
        )
    raise RuntimeError("game did not end")


def evaluate_theta(theta: np.ndarray, cfg: Config = CONFIG) -> EvalResult:
    """The greedy net with flat parameters ``theta`` against the random player (library code only)."""
    net = VNet(cfg.n_hidden)
    net.theta[:] = np.asarray(theta, dtype=np.float32)
    return evaluate(NetAgent(net), RandomAgent(), cfg.eval_games, cfg.eval_seed)


@dataclass
class LearningResult:
    passed: bool
    games: int
    seconds: float  # of training (the evaluations not included)
    curve: list  # (games, win rate) after each evaluation
    theta: np.ndarray
    plies: int = 0
    out_of_time: bool = False


def learning_check(pieces, cfg: Config = CONFIG) -> LearningResult:
    """Self-play from ``VNet(cfg.n_hidden, cfg.net_seed)`` with ``pieces``, evaluated every ``cfg.chunk``
    games from ``cfg.first_evaluation`` on, until the win rate against random reaches ``cfg.threshold``
    or ``cfg.max_games`` are played (or the next chunk would not fit into ``cfg.time_budget``).
    Raises :class:`Disagreement` at the first wrong value."""
    net = VNet(cfg.n_hidden, seed=cfg.net_seed)
    curve, games, plies, seconds, last = [], 0, 0, 0.0, 0.0
    while games < cfg.max_games:
        if seconds + last > cfg.time_budget:
            return LearningResult(False, games, seconds, curve, net.theta, plies, out_of_time=True)
        start = time.perf_counter()
        for g in range(games, games + cfg.chunk):
            rng = np.random.default_rng(cfg.train_seed * 100_003 + g)
            _, n = play_game(pieces, net, rng, cfg, f"self-play game {g + 1}")
            plies += n
        games += cfg.chunk
        last = time.perf_counter() - start
        seconds += last
        if games >= cfg.first_evaluation:
            curve.append((games, evaluate_theta(net.theta, cfg).win_rate))
            if curve[-1][1] >= cfg.threshold:
                return LearningResult(True, games, seconds, curve, net.theta, plies)
    return LearningResult(False, games, seconds, curve, net.theta, plies)
