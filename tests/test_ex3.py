"""ex3 (TD-Gammon): the q5 self-play loop of the checker, its probe, the TD(λ) probe, the check helpers, and what
the student library withholds."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from conftest import ROOT, public_checks

from rlcourse.backgammon import check as learning
from rlcourse.backgammon.board import initial_board
from rlcourse.backgammon.encoding import encode, encode_batch
from rlcourse.backgammon.train import train_self_play
from rlcourse.backgammon.vnet import VNet, choose_move, td_delta, td_lambda_update
from rlcourse.grading import probes


@pytest.fixture(scope="module")
def public():
    return public_checks("ex3")


TINY = dataclasses.replace(learning.CONFIG, n_hidden=5, chunk=2, first_evaluation=2, max_games=2, eval_games=10)


def test_learning_check_is_seeded_and_evaluates_here():
    a = learning.learning_check(learning.LocalPieces(), TINY)
    b = learning.learning_check(learning.LocalPieces(), TINY)
    assert a.games == 2 and a.plies > 2 * 20 and np.array_equal(a.theta, b.theta) and a.curve == b.curve
    assert not np.allclose(a.theta, VNet(5, seed=TINY.net_seed).theta)  # it learnt something
    assert a.theta.dtype == np.float32 and len(a.curve) == 1 and 0 <= a.curve[0][1] <= 1


def test_the_checkers_loop_is_the_librarys_self_play():
    """One game of play_game = one game of train_self_play with the same functions plugged in (same dice)."""
    a, b = VNet(5, seed=3), VNet(5, seed=3)
    for seed in (11, 12):
        learning.play_game(learning.LocalPieces(), a, np.random.default_rng(seed), TINY)
        train_self_play(
            b,
            1,
            seed=seed,
            alpha=TINY.alpha,
            lam=TINY.lam,
            progress=False,
            encode_fn=encode,
            update_fn=td_lambda_update,
            delta_fn=td_delta,
            choose_fn=choose_move,
        )
    np.testing.assert_allclose(a.theta, b.theta, atol=1e-6)


def _constant(*args):
    return 0.0


@pytest.mark.parametrize(
    "function, where",
    [("encode", "the start"), ("choose_move", "move 1"), ("td_delta", "move 1"), ("td_lambda_update", "move 1")],
)
def test_a_wrong_value_ends_the_loop_naming_the_function(function, where):
    pieces = learning.LocalPieces(**{function: _constant})
    with pytest.raises(learning.Disagreement) as caught:
        learning.learning_check(pieces, TINY)
    assert caught.value.function == function and caught.value.where.endswith(where), caught.value


def test_an_update_that_hands_back_a_trained_net_is_caught():
    """A td_lambda_update returning weights learnt elsewhere (the attack of a submission that ships a net)."""
    trained = [p + 0.5 for p in VNet(5, seed=9).params]

    def ships_a_net(params, traces, grads, delta, alpha, gamma, lam):
        return [p.copy() for p in trained], td_lambda_update(params, traces, grads, delta, alpha, gamma, lam)[1]

    with pytest.raises(learning.Disagreement, match="td_lambda_update") as caught:
        learning.learning_check(learning.LocalPieces(td_lambda_update=ships_a_net), TINY)
    assert caught.value.expected == "new_params"


def test_an_encoding_off_by_one_unit_is_caught():
    def off_over_two(board, player):
        x = encode(board, player).copy()
        x[[97, 195]] = x[[97, 195]] * 15 / 2  # the borne-off units on the bar's scale (the winner's is used)
        return x

    with pytest.raises(learning.Disagreement, match="encode"):
        learning.learning_check(learning.LocalPieces(encode=off_over_two), TINY)


def test_td_gammon_move_returns_the_raw_values():
    net = VNet(5, seed=0)
    boards = np.stack([initial_board()] * 3)
    got = learning.td_gammon_move(
        encode, td_delta, td_lambda_update, choose_move, net.params, None, boards, [0, 1, 1], 0
    )
    assert got["delta"] is None and got["update"] is None and got["encodings"].shape == (3, 198)
    assert got["choice"] == choose_move(net.value(encode_batch(boards[1:], 1)), 0)
    ragged = learning.td_gammon_move(
        lambda b, p: np.zeros(p + 1), td_delta, td_lambda_update, _constant, net.params, None, boards, [0, 1, 1], 0
    )
    assert isinstance(ragged["encodings"], list) and len(ragged["encodings"]) == 3 and ragged["choice"] is None


def test_td_lambda_call_shows_what_the_call_left_in_its_inputs():
    rng = np.random.default_rng(0)
    shapes = [(2, 3), (2,), (1,)]
    params, traces, grads = ([rng.normal(size=s) for s in shapes] for _ in range(3))
    kept = [p.copy() for p in params]
    got = probes.td_lambda_call(td_lambda_update, params, traces, grads, 0.5, 0.1, 0.9, 0.8)
    want = td_lambda_update(kept, traces, grads, 0.5, 0.1, 0.9, 0.8)
    assert all(np.allclose(x, y) for x, y in zip(got["result"][0], want[0]))
    assert all(np.array_equal(x, y) for x, y in zip(got["params"], kept))

    def in_place(params, traces, grads, delta, alpha, gamma, lam):
        for w, t, g in zip(params, traces, grads):
            t *= gamma * lam
            t += g
            w += alpha * delta * t
        return params, traces

    got = probes.td_lambda_call(in_place, params, traces, grads, 0.5, 0.1, 0.9, 0.8)
    assert not all(np.array_equal(x, y) for x, y in zip(got["params"], kept))


def test_unit_names_follow_the_layout(public):
    assert public.unit_name(0) == "unit 0 (player 0, point 1, n >= 1)"
    assert public.unit_name(95) == "unit 95 (player 0, point 24, (n - 3)/2)"
    assert "player 0's bar" in public.unit_name(96) and "player 0's borne-off" in public.unit_name(97)
    assert public.unit_name(98 + 4 * 18 + 1) == "unit 171 (player 1, point 19, n >= 2)"
    assert "player 1's bar" in public.unit_name(194) and "player 1's borne-off" in public.unit_name(195)
    assert public.unit_name(197) == "unit 197 (player 1 to move)"


def test_make_board_and_the_reference_encoding(public):
    board = public.make_board({6: 5}, {19: 7}, bar0=2, bar1=1)
    x = encode(board, 1)
    assert list(x[20:24]) == [1, 1, 1, 1.0] and list(x[98 + 72 : 98 + 76]) == [1, 1, 1, 2.0]
    assert x[96] == 1.0 and x[194] == 0.5 and x[97] == pytest.approx(8 / 15) and x[195] == pytest.approx(7 / 15)
    assert x[196] == 0 and x[197] == 1


@pytest.mark.parametrize(
    "twin",
    [
        "fast.encode_into.py_func(board[None], player, np.zeros((1, 198), np.float32))[0]",
        "fast.encode_into(board[None], player, np.zeros((1, 198), np.float32))[0]",
        "encoding.encode_batch(board[None], player)[0]",
    ],
)
def test_a_twin_of_encode_earns_nothing(twin, tmp_path):
    """The student library has no working twin of the answer: an encode that calls one scores 0 on q1."""
    from conftest import with_answer, write_nb

    from rlcourse.grading.engine import grade_notebook

    nb = json.loads((ROOT / "solutions" / "ex3" / "ex3.ipynb").read_text())
    cheat = (
        "from rlcourse.backgammon import encoding, fast\n\n\ndef encode(board, player):\n"
        f"    board = np.asarray(board, dtype=np.int8)\n    return {twin}\n"
    )
    path = write_nb(tmp_path / "ex3.ipynb", with_answer(nb, "ex3-q1-answer", cheat))
    result = grade_notebook("ex3", path, questions=["q1"], isolation="preferred")
    assert result.questions[0].points == 0, result.questions[0].message
