"""ex3 (TD-Gammon): the q5 learning harness, the TD(λ) probe, the check helpers, and what the sandbox withholds."""
from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from conftest import ROOT

from rlcourse.backgammon import check as learning
from rlcourse.backgammon.encoding import encode
from rlcourse.backgammon.vnet import td_lambda_update
from rlcourse.grading import probes
from rlcourse.grading.checks import collecting


@pytest.fixture(scope="module")
def public():
    spec = importlib.util.spec_from_file_location("ex3_public_for_tests", ROOT / "autograder" / "ex3" / "public.py")
    module = importlib.util.module_from_spec(spec)
    with collecting("tests.ex3.public", hidden=False):
        spec.loader.exec_module(module)
    return module


def test_train_chunk_is_reproducible_and_continues():
    a = learning.train_chunk(games=3, n_hidden=5)
    b = learning.train_chunk(games=3, n_hidden=5)
    assert a["games"] == 3 and a["plies"] > 3 * 20 and np.array_equal(a["theta"], b["theta"])
    fresh = learning.train_chunk(games=0, n_hidden=5)["theta"]
    assert not np.allclose(a["theta"], fresh)                      # it learnt something
    c = learning.train_chunk(theta=a["theta"], games_done=3, games=2, n_hidden=5)
    assert c["games"] == 5 and c["theta"].dtype == np.float32 and c["theta"].shape == a["theta"].shape


def test_evaluate_theta_plays_the_random_player():
    theta = learning.train_chunk(games=0)["theta"]
    result = learning.evaluate_theta(theta, games=20, seed=1)
    assert result.games == 20 and 0 <= result.wins <= 20


def test_td_lambda_trace_matches_the_reference_and_sees_in_place_updates():
    rng = np.random.default_rng(0)
    shapes = [(2, 3), (2,), (1,)]
    params, traces = [rng.normal(size=s) for s in shapes], [rng.normal(size=s) for s in shapes]
    grads = [[rng.normal(size=s) for s in shapes] for _ in range(3)]
    got = probes.td_lambda_trace(td_lambda_update, params, traces, grads, [0.5, -0.2, 0.1], 0.1, 0.9, 0.8)
    p, e = params, traces
    for k, (g, d) in enumerate(zip(grads, [0.5, -0.2, 0.1])):
        p, e = td_lambda_update(p, e, g, d, 0.1, 0.9, 0.8)
        assert all(np.allclose(x, y) for x, y in zip(got["params"][k], p))
        assert all(np.allclose(x, y) for x, y in zip(got["traces"][k], e))
    assert got["modified"] == []

    def in_place(params, traces, grads, delta, alpha, gamma, lam):
        for w, t, g in zip(params, traces, grads):
            t *= gamma * lam
            t += g
            w += alpha * delta * t
        return params, traces

    assert probes.td_lambda_trace(in_place, params, traces, grads[:1], [0.5], 0.1, 0.9, 0.8)["modified"] == \
        ["params", "traces"]
    with pytest.raises(TypeError, match="pair"):
        probes.td_lambda_trace(lambda *a: a[0], params, traces, grads[:1], [0.5], 0.1, 0.9, 0.8)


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
    assert list(x[20:24]) == [1, 1, 1, 1.0] and list(x[98 + 72:98 + 76]) == [1, 1, 1, 2.0]
    assert x[96] == 1.0 and x[194] == 0.5 and x[97] == pytest.approx(8 / 15) and x[195] == pytest.approx(7 / 15)
    assert x[196] == 0 and x[197] == 1


@pytest.mark.parametrize("call", ["encode_into.py_func", "encode_into"])
def test_the_compiled_twin_of_encode_is_withheld(call):
    from rlcourse.course import load
    from rlcourse.grading.engine import _protected
    from rlcourse.grading.notebook import answer_cells, read_notebook, setup_cells
    from rlcourse.grading.sandbox import Limits, LoadRequest, StudentError, StudentProcess

    course = load(ROOT, check_notebooks=False)
    ex = course.exercise("ex3")
    nb = read_notebook(ex.source)
    cheat = {"name": "cheat", "source": "from rlcourse.backgammon.fast import encode_into\n"
                                        "def cheat(board, player):\n"
                                        f"    return {call}(board[None], player, "
                                        "np.zeros((1, 198), np.float32))[0]\n"}
    with StudentProcess(Limits(60, ex.memory_mb)) as student:
        student.load(LoadRequest(cells=answer_cells(nb, "ex3") + [cheat], trusted_cells=setup_cells(nb, "ex3"),
                                 preload=list(ex.preload), withhold=list(ex.withhold), protected=_protected(course)))
        board = np.zeros(26, dtype=np.int8)
        board[6], board[19] = 5, -5
        with pytest.raises(StudentError, match="reference encode_into is not available"):
            student.cheat(board, 0)
