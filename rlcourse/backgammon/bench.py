"""Benchmark of lecture part 3 (TD-Gammon): rules against GNU Backgammon, speeds, a short training.

* Rules: afterstates of random-play positions × all 21 rolls compared with gnubg's moves
  (``rlcourse.backgammon.gnubg_ref``): the mismatch count, and how many moves were rebuilt exactly.
* Speeds: afterstate generations per second (compiled engine, the readable reference, and gnubg's
  ``find_best_moves``, which also scores every move at 0-ply); V-network evaluation of one position and
  of a move's afterstates with numpy (BLAS), torch and the compiled kernel; self-play TD(λ) games/s
  and where a ply's time goes.
* Learning: a short self-play run against the random player; pubeval and gnubg as yardsticks.
* Strength of the shipped net ``data/td_gammon_40.npz``: 5 000 games against random and against pubeval
  (goals ≥ 99 % and ≥ 60 %), 2 000 against gnubg 0-ply beginner and expert, with 95 % intervals.
"""

from __future__ import annotations

import time

import numpy as np

from rlcourse.bench import Figure

PUBLISHED = "TD(0), 80 hidden: 62.9 % vs pubeval after ~200 000 games"


def _rate(fn, items, repeat: int = 1) -> float:
    t = time.perf_counter()
    for _ in range(repeat):
        for it in items:
            fn(*it)
    return repeat * len(items) / (time.perf_counter() - t)


def _us(fn, n: int) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1e6


def _rules_figures(quick: bool) -> list[Figure]:
    from rlcourse.backgammon import gnubg_ref as G

    n_pos = 60 if quick else 47_620  # × 21 rolls: 1 260 / 1 000 020 pairs
    t = time.perf_counter()
    v = G.verify(n_pos, seed=20261212, progress=not quick)
    seconds = time.perf_counter() - t
    return [
        Figure(
            "position × dice pairs compared with gnubg",
            v.pairs,
            "pairs",
            "≥ 1 000 000" if not quick else "",
            "issue 4",
            None if quick else v.pairs >= 1_000_000,
        ),
        Figure("mismatches with gnubg", v.mismatches, "", "= 0", "gnubg find_best_moves", v.mismatches == 0),
        Figure(
            "pairs with a checker on the bar / in bear-off", v.bar_pairs, "pairs", "", f"{v.bearoff_pairs} bear-off"
        ),
        Figure(
            "gnubg moves rebuilt exactly / matched by 0-ply score (bear-off tuple cut by the binding)",
            v.exact,
            "moves",
            "",
            f"{v.by_score} by score",
        ),
        Figure("verification time", seconds, "s", "", ""),
    ] + ([Figure("example mismatch", 1, "", "", str(v.examples[0]), False)] if v.examples else [])


def _speed_figures(quick: bool) -> list[Figure]:
    import gnubg

    from rlcourse.backgammon import board as B
    from rlcourse.backgammon import gnubg_ref as G
    from rlcourse.backgammon import rules as R
    from rlcourse.backgammon.fast import afterstates_relative_fast

    rng = np.random.default_rng(1)
    positions = R.random_positions(100 if quick else 2000, rng)
    rels = [np.array(s if p == 0 else B.flip(s), dtype=np.int8) for s, p in positions]
    fast_items = [(r, d1, d2) for r in rels for d1, d2 in R.DICE_ROLLS]
    ref_items = [(tuple(int(x) for x in r), d1, d2) for r, d1, d2 in fast_items[: len(fast_items) // 4]]
    ci, ec = G._contexts()
    g_items = [(B.to_gnubg(np.array(s), p), ci, ec, d) for s, p in positions for d in R.DICE_ROLLS]
    for fn, items in ((afterstates_relative_fast, fast_items), (gnubg.find_best_moves, g_items)):
        fn(*items[0])  # load the compiled code / nets
    fast = _rate(afterstates_relative_fast, fast_items, repeat=3)
    ref = _rate(R.afterstates_relative.__wrapped__, ref_items)  # without the memo
    gn = _rate(gnubg.find_best_moves, g_items)
    return [
        Figure(
            "afterstate generations (compiled engine)",
            fast,
            "positions×rolls/s",
            "",
            f"gnubg {gn:.0f}/s (with 0-ply scoring)",
        ),
        Figure("afterstate generations (readable reference, no memo)", ref, "positions×rolls/s", "", ""),
        Figure("gnubg find_best_moves (generation + 0-ply evaluation of every move)", gn, "positions×rolls/s", "", ""),
    ]


def _net_figures(quick: bool) -> list[Figure]:
    import torch

    from rlcourse.backgammon import board as B
    from rlcourse.backgammon.encoding import encode_batch
    from rlcourse.backgammon.fast import afterstates_fast, forward_into
    from rlcourse.backgammon.vnet import VNet

    torch.set_num_threads(1)
    net = VNet(seed=0)
    X20 = encode_batch(afterstates_fast(B.initial_board(), (3, 1), 0)[:16], 1)
    X20 = np.concatenate([X20, X20[:4]])  # 20 afterstates, a typical move
    X1 = X20[:1]
    W1, b1, w2, b2 = (torch.tensor(p) for p in net.params)

    def torch_forward(X):
        with torch.no_grad():
            return torch.sigmoid(torch.sigmoid(torch.from_numpy(X) @ W1.T + b1) @ w2 + b2)

    h, v = np.empty((20, 40), np.float32), np.empty(20, np.float32)
    n = 200 if quick else 20000
    res = {}
    for name, fn in [
        ("numpy", net.forward),
        ("torch", torch_forward),
        ("compiled", lambda X: forward_into(net.theta, X, 40, h, v)),
    ]:
        res[name] = (_us(lambda: fn(X1), n), _us(lambda: fn(X20), n))
    # measured in isolation; inside the training loop numpy's BLAS call cost ~200 µs (thread wake-ups
    # between compiled steps), so training uses the compiled kernel
    return [
        Figure(
            f"V-net forward, {name}: 1 position / 20 afterstates",
            one,
            "µs",
            "",
            f"{twenty:.1f} µs for 20" + (" (used in training)" if name == "compiled" else ""),
        )
        for name, (one, twenty) in res.items()
    ]


def _training_figures(quick: bool) -> list[Figure]:
    from rlcourse.backgammon.agents import NetAgent, PubevalAgent, RandomAgent
    from rlcourse.backgammon.evaluate import evaluate
    from rlcourse.backgammon.train import train_self_play
    from rlcourse.backgammon.vnet import VNet

    net = VNet(seed=0)
    train_self_play(net, 5, seed=99, progress=False)  # warm the compiled kernels
    net = VNet(seed=0)
    games = 30 if quick else 4000
    log = train_self_play(net, games, seed=0, progress=not quick)
    figures = [
        Figure(
            "self-play TD(λ) training, 198-40-1, one process",
            log.games_per_second,
            "games/s",
            "≥ 100",
            f"{log.plies / log.games:.0f} plies/game",
            log.games_per_second >= 100,
        )
    ]
    figures += _ply_split(net)
    if not quick:
        r = evaluate(NetAgent(net), RandomAgent(), 2000, seed=1)
        figures.append(
            Figure(
                f"net after {games} self-play games vs random (2000 games)",
                100 * r.win_rate,
                "%",
                "≥ 90",
                f"95 % CI [{100 * r.ci95[0]:.1f}, {100 * r.ci95[1]:.1f}], {r.points_per_game:+.2f} ppg",
                r.win_rate >= 0.9,
            )
        )
        r = evaluate(NetAgent(net), PubevalAgent(), 1000, seed=2)
        figures.append(
            Figure(
                f"net after {games} self-play games vs pubeval (1000 games)",
                100 * r.win_rate,
                "%",
                "",
                f"95 % CI [{100 * r.ci95[0]:.1f}, {100 * r.ci95[1]:.1f}]; {PUBLISHED}",
            )
        )
        r = evaluate(PubevalAgent(), RandomAgent(), 1000, seed=3)
        figures.append(
            Figure(
                "pubeval vs random (1000 games)",
                100 * r.win_rate,
                "%",
                "",
                f"95 % CI [{100 * r.ci95[0]:.1f}, {100 * r.ci95[1]:.1f}]",
            )
        )
        try:
            from rlcourse.backgammon.agents import GnubgAgent

            r = evaluate(GnubgAgent("expert"), PubevalAgent(), 300, seed=4)
            figures.append(
                Figure(
                    "gnubg 0-ply expert vs pubeval (300 games)",
                    100 * r.win_rate,
                    "%",
                    "",
                    f"95 % CI [{100 * r.ci95[0]:.1f}, {100 * r.ci95[1]:.1f}]",
                )
            )
        except ImportError:
            pass
    return figures


def _ply_split(net) -> list[Figure]:
    """Time of each stage of a self-play ply, on positions of one recorded game."""
    from rlcourse.backgammon.agents import NetAgent
    from rlcourse.backgammon.evaluate import play_game
    from rlcourse.backgammon.fast import afterstates_fast, encode_into, forward_into, td_lambda_step

    _, _, hist = play_game(NetAgent(net), NetAgent(net), np.random.default_rng(5), record=True)
    A = [afterstates_fast(b, d, p) for b, p, d, _ in hist]
    X = [encode_into(a, 1 - p, np.empty((len(a), 198), np.float32)) for a, (_, p, _, _) in zip(A, hist)]
    h, v = np.empty((1000, 40), np.float32), np.empty(1000, np.float32)
    e, theta = np.zeros_like(net.theta), net.theta.copy()
    stages = {
        "move generation": lambda: [afterstates_fast(b, d, p) for b, p, d, _ in hist],
        "encoding": lambda: [
            encode_into(a, 1 - p, np.empty((len(a), 198), np.float32)) for a, (_, p, _, _) in zip(A, hist)
        ],
        "network forward": lambda: [forward_into(theta, x, 40, h, v) for x in X],
        "gradient + traces + update": lambda: [td_lambda_step(theta, e, x[0], h[0], 0.5, 0.0, 0.1, 0.7, 40) for x in X],
    }
    out = []
    for name, fn in stages.items():
        fn()
        t = time.perf_counter()
        for _ in range(5):
            fn()
        out.append(Figure(f"per ply: {name}", (time.perf_counter() - t) / 5 / len(hist) * 1e6, "µs", "", ""))
    return out


def _strength_figures(quick: bool) -> list[Figure]:
    """The shipped net (data/td_gammon_40.npz) against random, pubeval and gnubg 0-ply, 95 % Wilson intervals."""
    from rlcourse.backgammon.agents import GnubgAgent, NetAgent, PubevalAgent, RandomAgent
    from rlcourse.backgammon.evaluate import evaluate
    from rlcourse.backgammon.play import DEFAULT_NET
    from rlcourse.backgammon.vnet import VNet

    if not DEFAULT_NET.is_file():
        return [Figure("shipped net data/td_gammon_40.npz", 0, "", "exists", "issue 4", False)]
    net = VNet.load(DEFAULT_NET)
    with np.load(DEFAULT_NET) as f:
        trained = (
            f"{int(f['games'])} self-play games, seed {int(f['seed'])}, α {float(f['alpha']):g}, λ {float(f['lam']):g}"
        )
    n, n_gnubg = (40, 20) if quick else (5000, 2000)
    matches = [
        ("random", RandomAgent(), n, 101, "≥ 99", 0.99, trained),
        ("pubeval", PubevalAgent(), n, 102, "≥ 60", 0.60, PUBLISHED),
        ("gnubg 0-ply beginner (noise 0.06)", GnubgAgent("beginner"), n_gnubg, 103, "", None, ""),
        ("gnubg 0-ply expert (noise 0)", GnubgAgent("expert"), n_gnubg, 104, "", None, ""),
    ]
    figures = []
    for name, opponent, games, seed, goal, threshold, ref in matches:
        t = time.perf_counter()
        r = evaluate(NetAgent(net), opponent, games, seed=seed, progress=not quick)
        detail = (
            f"95 % CI [{100 * r.ci95[0]:.1f}, {100 * r.ci95[1]:.1f}], {r.points_per_game:+.3f} points/game, "
            f"{time.perf_counter() - t:.0f} s"
        )
        figures.append(
            Figure(
                f"shipped net vs {name} ({games} games)",
                100 * r.win_rate,
                "%",
                goal,
                f"{detail}; {ref}" if ref else detail,
                None if (quick or threshold is None) else r.win_rate >= threshold,
            )
        )
    return figures


def run(quick: bool = False) -> list[Figure]:
    return (
        _speed_figures(quick)
        + _net_figures(quick)
        + _training_figures(quick)
        + _strength_figures(quick)
        + _rules_figures(quick)
    )
