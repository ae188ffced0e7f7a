"""Hidden checks of ex3 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

import numpy as np

from rlcourse.backgammon.rules import random_positions
from rlcourse.backgammon.vnet import td_delta
from rlcourse.grading.checks import check, expect_close, public_checks

_public = public_checks()  # the public module's helpers


@check("q1", "positions from random games (contact, bar, bear-off), the player on roll to move", weight=2)
def hidden_encode_random(student):
    positions = random_positions(3000, np.random.default_rng(300))[::100]
    for k, (state, player) in enumerate(positions):
        board = np.array(state, dtype=np.int8)
        _public.expect_encoding(
            student, board, player, f"random-play position {k} (board {list(state)}), player {player} to move"
        )
        _public.expect_encoding(student, board, 1 - player, f"random-play position {k}, player {1 - player} to move")


@check("q1", "extreme positions: everything on the bar, nearly everything borne off")
def hidden_encode_extremes(student):
    mk = _public.make_board
    cases = [
        (mk({}, {}, 15, 15), 0),
        (mk({1: 1}, {24: 1}), 1),
        (mk({1: 15}, {24: 15}), 0),
        (mk({3: 2}, {22: 14}, 0, 1), 1),
    ]
    for board, player in cases:
        _public.expect_encoding(student, board, player, f"board {board.tolist()}, player {player} to move")


@check("q2", "TD(0), gamma < 1, lam = 1, several shapes")
def hidden_update_params(student):
    for seed, alpha, gamma, lam in ((120, 0.1, 1.0, 0.0), (121, 0.3, 0.9, 1.0), (122, 0.01, 0.95, 0.5)):
        _public.expect_update(
            student,
            _public.update_case(seed, steps=3),
            alpha,
            gamma,
            lam,
            f"3 steps, alpha {alpha}, gamma {gamma}, lam {lam}",
        )


@check("q2", "the 198-40-1 network's shapes")
def hidden_update_big(student):
    rng = np.random.default_rng(123)
    shapes = [(40, 198), (40,), (40,), (1,)]
    params, traces = [rng.normal(size=s) for s in shapes], [0.1 * rng.normal(size=s) for s in shapes]
    grads = [[0.05 * rng.normal(size=s) for s in shapes] for _ in range(2)]
    _public.expect_update(
        student,
        (params, traces, grads, [0.2, -0.1]),
        0.1,
        1.0,
        0.7,
        "2 steps with parameter shapes (40, 198), (40,), (40,), (1,)",
    )


@check("q3", "random values, both cases")
def hidden_delta_random(student):
    rng = np.random.default_rng(130)
    for _ in range(10):
        v, v_next = (float(x) for x in rng.random(2))
        z, done = float(rng.integers(2)), bool(rng.integers(2))
        expect_close(
            student.td_delta(v, v_next, z, done),
            td_delta(v, v_next, z, done),
            call=f"td_delta({v:.4f}, {v_next:.4f}, {z}, {done})",
        )


@check("q4", "random value arrays, one afterstate, ties for player 1")
def hidden_choose_random(student):
    rng = np.random.default_rng(140)
    cases = [(rng.random(n).round(2), int(rng.integers(2))) for n in (1, 2, 7, 30, 300)]
    cases += [(np.array([0.4, 0.2, 0.2, 0.9]), 1), (np.array([0.7]), 1), (np.full(5, 0.5), 0), (np.full(5, 0.5), 1)]
    for values, player in cases:
        _public.expect_choice(student, values, player, f"{len(values)} afterstate values, player {player}")
