"""The learning check of ex3 q5: the student's four functions drive the library's self-play loop.

Training runs in the student's process (:func:`train_chunk`, called by the check with the student's
``encode``, ``td_lambda_update``, ``td_delta`` and ``choose_move``), a chunk of games at a time; the
parameters come back over the wire as one flat array and are evaluated in the checker's process with
the library's :class:`~rlcourse.backgammon.agents.NetAgent` against
:class:`~rlcourse.backgammon.agents.RandomAgent` (:func:`evaluate_theta`), so a submission cannot
fake its win rate. :func:`learning_check` does both in one process (tests, measurements).

Why these numbers (measured, 198-40-1, α = 0.1, λ = 0.7): self-play nets hover around 50 % against
random for the first 1500-2500 games (the output bias swings with the latest outcomes while the
position features are still flat), then jump to 99-100 % within a few hundred games. The reference
functions written in plain Python train at 15-25 games/s on one loaded core (the compiled default
path: 150-200 games/s), so up to MAX_GAMES games take 2-4 minutes.
"""
from __future__ import annotations

import time

import numpy as np

from .agents import NetAgent, RandomAgent
from .encoding import encode as _ref_encode
from .evaluate import EvalResult, evaluate
from .train import TrainingLog, train_self_play
from .vnet import VNet
from .vnet import choose_move as _ref_choose
from .vnet import td_delta as _ref_delta
from .vnet import td_lambda_update as _ref_update

N_HIDDEN = 40
ALPHA, LAMBDA = 0.1, 0.7       # train_self_play's defaults
NET_SEED = 0                   # initial weights of the checked net
TRAIN_SEED = 0                 # dice of the self-play games (chunk k uses TRAIN_SEED * 100_003 + games so far)
CHUNK = 500                    # games per call into the student's process
FIRST_EVALUATION = 1500        # no evaluation before: the plateau around 50 % lasts at least this long
MAX_GAMES = 4000
EVAL_GAMES = 400               # against RandomAgent, half as player 0 and half as player 1
EVAL_SEED = 2026
THRESHOLD = 0.90               # win rate; 400 games: 95 % interval about ±3 points. After the jump the
                               # reference is at 94-100 %; "both players maximise" reaches 81-88 % (q4 catches it)
TIME_BUDGET = 540.0            # s of training before the check gives up (q5's time_limit is 600 s)


def _pieces(encode, td_lambda_update, td_delta, choose_move) -> dict:
    """The four hooks of train_self_play; ``None`` is the library's Python reference (not the compiled
    default path, so that timings and numerics are those of plugged-in functions)."""
    return {"encode_fn": encode or _ref_encode, "update_fn": td_lambda_update or _ref_update,
            "delta_fn": td_delta or _ref_delta, "choose_fn": choose_move or _ref_choose}


def train_chunk(encode=None, td_lambda_update=None, td_delta=None, choose_move=None,
                theta: np.ndarray | None = None, games_done: int = 0, games: int = CHUNK, *,
                n_hidden: int = N_HIDDEN, net_seed: int = NET_SEED, train_seed: int = TRAIN_SEED,
                alpha: float = ALPHA, lam: float = LAMBDA) -> dict:
    """Continue self-play TD(λ) of the net with flat parameters ``theta`` (``None``: a fresh
    ``VNet(n_hidden, net_seed)``) for ``games`` games, with the given pieces.

    Returns plain data: ``theta`` (float32), ``games`` (done in all), ``seconds``, ``plies``, ``wins0``
    (self-play games won by player 0 in this chunk)."""
    net = VNet(n_hidden, seed=net_seed)
    if theta is not None:
        net.theta[:] = np.asarray(theta, dtype=np.float32)
    log = TrainingLog()
    start = time.perf_counter()
    train_self_play(net, games, seed=train_seed * 100_003 + games_done, alpha=alpha, lam=lam, progress=False,
                    log=log, **_pieces(encode, td_lambda_update, td_delta, choose_move))
    return {"theta": net.theta.copy(), "games": games_done + games, "seconds": time.perf_counter() - start,
            "plies": log.plies, "wins0": log.wins0}


def evaluate_theta(theta: np.ndarray, n_hidden: int = N_HIDDEN, games: int = EVAL_GAMES,
                   seed: int = EVAL_SEED) -> EvalResult:
    """The greedy net with flat parameters ``theta`` against the random player (library code only)."""
    net = VNet(n_hidden)
    net.theta[:] = np.asarray(theta, dtype=np.float32)
    return evaluate(NetAgent(net), RandomAgent(), games, seed)


def learning_check(encode=None, td_lambda_update=None, td_delta=None, choose_move=None, *,
                   max_games: int = MAX_GAMES, chunk: int = CHUNK, first_evaluation: int = FIRST_EVALUATION,
                   threshold: float = THRESHOLD, **train_kwargs) -> dict:
    """Train chunk by chunk (evaluating from ``first_evaluation`` games on) until the net wins at least
    ``threshold`` of EVAL_GAMES against random, or ``max_games`` are played. One process."""
    theta, games, curve, seconds = None, 0, [], 0.0
    while games < max_games:
        got = train_chunk(encode, td_lambda_update, td_delta, choose_move, theta, games, chunk, **train_kwargs)
        theta, games, seconds = got["theta"], got["games"], seconds + got["seconds"]
        if games >= first_evaluation:
            result = evaluate_theta(theta, train_kwargs.get("n_hidden", N_HIDDEN))
            curve.append((games, result.win_rate))
            if result.win_rate >= threshold:
                break
    passed = bool(curve) and curve[-1][1] >= threshold
    return {"passed": passed, "games": games, "train_seconds": seconds, "curve": curve, "theta": theta}


def _load_kernels() -> None:
    """Play one tiny self-play game with the Python references, so that the compiled kernels the loop
    needs (move generation, forward pass; every argument layout) are loaded now: this module is
    preloaded by ex3, and in the closed grading sandbox numba's first call of a kernel needs ctypes,
    which is refused. The compiled twins of the answers (encode_into, td_lambda_step) stay cold."""
    train_self_play(VNet(2, seed=0), 1, seed=0, progress=False, **_pieces(None, None, None, None))


_load_kernels()
