"""Self-play TD(λ) for the V-network (TD-Gammon 0.0).

Each move, the player on roll evaluates every legal afterstate a with the net, V(x(a)) with the
opponent to move, and takes the greedy one (player 0 max, player 1 min). With s the position before
the move and s' the chosen afterstate::

    δ = z − V(s)   if s' ends the game (z = 1 if player 0 won, else 0)
    δ = V(s') − V(s) otherwise                      (γ = 1, no intermediate reward)
    e ← γλ e + ∇V(s);   θ ← θ + α δ e               (traces reset at each game)

V(s') is the value computed for the move choice (with θ before this step's update), as in Tesauro's
on-line TD(λ). The student's ex3 functions can be plugged in (``encode_fn``, ``update_fn``,
``delta_fn``, ``choose_fn``); by default the library's in-place, vectorised versions run.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from .board import initial_board
from .fast import afterstates_fast, encode_into, forward_into, td_lambda_step
from .rules import opening_roll
from .vnet import VNet


@dataclass
class TrainingLog:
    games: int = 0
    plies: int = 0
    seconds: float = 0.0
    wins0: int = 0  # self-play games won by player 0
    curve: list = field(default_factory=list)  # (games, evaluation result) pairs
    checkpoints: list = field(default_factory=list)

    @property
    def games_per_second(self) -> float:
        return self.games / self.seconds if self.seconds else 0.0


def _game(
    net: VNet,
    rng: np.random.Generator,
    alpha: float,
    lam: float,
    gamma: float,
    e: np.ndarray,
    g: np.ndarray,
    hooks: dict,
) -> tuple[int, int]:
    """Play one self-play game, updating ``net`` on-line; returns (winner, plies)."""
    encode_fn, update_fn, delta_fn, choose_fn = (hooks.get(k) for k in ("encode", "update", "delta", "choose"))
    state = initial_board()
    player, dice = opening_roll(rng)
    rolls = rng.integers(1, 7, size=(512, 2))
    x = _encode(encode_fn, state[None], player)[0]
    h, v = _forward(net, x[None])
    h, v = h[0], float(v[0])
    e[:] = 0.0
    traces = None
    for ply in range(100000):
        A = afterstates_fast(state, dice, player)
        X = _encode(encode_fn, A, 1 - player)
        H, V = _forward(net, X)
        k = choose_fn(V, player) if choose_fn else int(np.argmax(V) if player == 0 else np.argmin(V))
        nxt = A[k]
        done_0, done_1 = nxt.max() <= 0, nxt.min() >= 0
        terminated = bool(done_0 or done_1)
        outcome = 1.0 if done_0 else 0.0
        delta = (
            delta_fn(v, float(V[k]), outcome, terminated)
            if delta_fn
            else ((outcome - v) if terminated else (float(V[k]) - v))
        )
        if update_fn is None:
            td_lambda_step(net.theta, e, x, h, v, delta, alpha, gamma * lam, net.n_hidden)
        else:
            grads = _split(net, net.grad_from(x, h, v, out=g))
            traces = traces if traces is not None else [np.zeros_like(p) for p in net.params]
            new_params, traces = update_fn(net.params, traces, grads, delta, alpha, gamma, lam)
            net.params = new_params
        if terminated:
            return (0 if done_0 else 1), ply + 1
        state, player = nxt, 1 - player
        dice = (int(rolls[ply % 512, 0]), int(rolls[ply % 512, 1]))
        x, h, v = X[k], H[k], float(V[k])
    raise RuntimeError("game did not end")


def _forward(net: VNet, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """net.forward, compiled (no BLAS thread wake-ups for these tiny products)."""
    h = np.empty((X.shape[0], net.n_hidden), dtype=np.float32)
    v = np.empty(X.shape[0], dtype=np.float32)
    forward_into(net.theta, X, net.n_hidden, h, v)
    return h, v


def _encode(encode_fn, boards: np.ndarray, player: int) -> np.ndarray:
    if encode_fn is None:
        return encode_into(boards, player, np.empty((boards.shape[0], 198), dtype=np.float32))
    return np.stack([np.asarray(encode_fn(b, player), dtype=np.float32) for b in boards])


def _split(net: VNet, flat: np.ndarray) -> list[np.ndarray]:
    H, n = net.n_hidden, net.n_hidden * 198
    return [
        flat[:n].reshape(H, 198).copy(),
        flat[n : n + H].copy(),
        flat[n + H : n + 2 * H].copy(),
        flat[n + 2 * H :].copy(),
    ]


def train_self_play(
    net: VNet,
    games: int,
    seed: int,
    alpha: float = 0.1,
    lam: float = 0.7,
    gamma: float = 1.0,
    progress: bool = True,
    checkpoint_every: int = 0,
    checkpoint_dir: str | Path | None = None,
    evaluate_every: int = 0,
    evaluate_fn: Callable[[VNet], object] | None = None,
    encode_fn=None,
    update_fn=None,
    delta_fn=None,
    choose_fn=None,
    log: TrainingLog | None = None,
) -> TrainingLog:
    """Train ``net`` in place by ``games`` self-play games of TD(λ); seeded and reproducible.

    ``checkpoint_every`` games the net is saved to ``checkpoint_dir/td_gammon_<games>.npz``;
    ``evaluate_every`` games ``evaluate_fn(net)`` is recorded in ``log.curve``. Pass ``log`` to
    continue a previous log (its game count goes on)."""
    rng = np.random.default_rng(seed)
    log = log or TrainingLog()
    e = np.zeros_like(net.theta)
    g = np.zeros_like(net.theta)
    hooks = {"encode": encode_fn, "update": update_fn, "delta": delta_fn, "choose": choose_fn}
    if checkpoint_every and checkpoint_dir is not None:
        Path(checkpoint_dir).mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    for _ in tqdm(range(games), disable=not progress, desc="self-play", unit="game"):
        winner, plies = _game(net, rng, alpha, lam, gamma, e, g, hooks)
        log.games += 1
        log.plies += plies
        log.wins0 += winner == 0
        if evaluate_every and evaluate_fn is not None and log.games % evaluate_every == 0:
            log.seconds += time.perf_counter() - t0
            log.curve.append((log.games, evaluate_fn(net)))
            t0 = time.perf_counter()
        if checkpoint_every and checkpoint_dir is not None and log.games % checkpoint_every == 0:
            path = Path(checkpoint_dir) / f"td_gammon_{log.games}.npz"
            net.save(path, games=log.games)
            log.checkpoints.append(str(path))
    log.seconds += time.perf_counter() - t0
    return log


def train_stage(
    out: Path,
    games: int,
    seed: int,
    alpha: float,
    lam: float,
    hidden: int,
    init: Path | None = None,
    checkpoint_every: int = 0,
) -> dict:
    """One training stage of ``rlcourse train td-gammon``, exactly as the shipped net was trained: VNet(hidden,
    seed) (or the saved net ``init``: a further stage, e.g. with a smaller α, whose own seed gives its dice),
    then :func:`train_self_play`; saved to ``out`` with every stage so far written in it. Returns the summary
    the command prints. Raises ValueError when ``init`` is not a saved V-network."""
    stage = f"{games} games, seed {seed}, alpha {alpha:g}, lambda {lam:g}"
    if init is None:
        net, games_before, stages = VNet(hidden, seed=seed), 0, [stage]
    else:
        try:
            net = VNet.load(init)
            with np.load(init) as f:
                games_before = int(f["games"]) if "games" in f.files else 0
                stages = [str(x) for x in f["stages"]] if "stages" in f.files else []
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"--init {init} is not a saved V-network ({exc})") from None
        stages.append(stage)
    checkpoints = out.with_name(out.stem + "_checkpoints") if checkpoint_every else None
    log = train_self_play(
        net,
        games,
        seed=seed,
        alpha=alpha,
        lam=lam,
        progress=True,
        checkpoint_every=checkpoint_every,
        checkpoint_dir=checkpoints,
    )
    net.save(out, games=games_before + log.games, seed=seed, alpha=alpha, lam=lam, stages=np.array(stages))
    return {
        "out": str(out),
        "games": games_before + log.games,
        "seed": seed,
        "alpha": alpha,
        "lam": lam,
        "hidden": hidden,
        "seconds": round(log.seconds, 1),
        "games_per_second": round(log.games_per_second, 1),
        "wins_player0": log.wins0,
        "checkpoints": log.checkpoints,
    }
