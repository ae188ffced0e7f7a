"""`rlcourse train td-gammon` (same code path as the library call), move notation, the terminal game,
`rlcourse play backgammon`."""

import re

import numpy as np
from conftest import rlcourse_cli

from rlcourse.backgammon import board as B
from rlcourse.backgammon import rules as R
from rlcourse.backgammon.board import make_board
from rlcourse.backgammon.play import ask_choice, draw_board, legal_moves, play_terminal
from rlcourse.backgammon.train import train_self_play
from rlcourse.backgammon.vnet import VNet


# ---------------------------------------------------------------- notation
def notations(board, dice, player):
    return [text for _, text in legal_moves(board, dice, player)]


def test_opening_moves_in_standard_notation():
    start = B.initial_board()
    assert set(notations(start, (3, 1), 0)) >= {"8/5 6/5", "24/21 24/23", "13/10 6/5", "24/20"}
    assert set(notations(start, (6, 5), 0)) >= {"24/13", "24/18 13/8", "13/7 13/8"}
    assert set(notations(start, (4, 4), 0)) >= {"24/16(2)", "13/9(4)", "24/20(2) 13/9(2)", "13/5(2)"}
    # O counts its points the other way on the same board: its 3-1 point move is 17/20 19/20
    assert "17/20 19/20" in notations(start, (3, 1), 1)
    assert len(notations(start, (3, 1), 0)) == len(R.afterstates(start, (3, 1), 0)) == 16


def test_a_checker_moving_on_from_where_another_landed_is_one_move():
    b = make_board({24: 1, 23: 1, 13: 5, 8: 3, 6: 5}, {18: 2, 17: 1, 19: 5, 12: 5, 1: 2})
    moves = notations(b, (6, 1), 0)
    assert "24/17*" in moves and "24/23 23/17*" not in moves and "23/17*/16" in moves


def test_hits_bar_entry_and_bear_off():
    b = make_board({24: 1, 13: 2, 6: 3}, {20: 1, 18: 1, 3: 2}, bar0=1)
    moves = notations(b, (5, 2), 0)
    assert "bar/20*/18*" in moves and "bar/23 6/1" in moves and "bar/20* 24/22" in moves
    assert all(m.startswith("bar/") for m in moves)  # enter first
    assert notations(make_board({13: 1}, {7: 1}), (3, 3), 0) == ["13/7*/1"]
    b = make_board({6: 2, 5: 1, 2: 3}, {20: 1, 24: 6})
    assert sorted(notations(b, (6, 4), 0)) == ["6/off 5/1", "6/off 6/2"]
    assert notations(b, (6, 6), 0) == ["6/off(2) 5/off 2/off"]  # from the highest point
    b = make_board({6: 2, 5: 1, 2: 3}, {19: 1, 24: 6, 8: 1}, bar1=1)
    assert sorted(notations(b, (6, 3), 1)) == ["bar/3 8/14", "bar/9"]


def apply_notation(board: np.ndarray, text: str, player: int) -> np.ndarray:
    """An independent reading of the notation: move each checker, send each * blot to the bar."""
    b = board.astype(int).copy()
    sign, own_bar, opp_bar = (1, 25, 0) if player == 0 else (-1, 0, 25)
    for part in text.split():
        m = re.fullmatch(r"(.+?)(?:\((\d)\))?", part)
        points, times = m.group(1).split("/"), int(m.group(2) or 1)
        for _ in range(times):
            b[own_bar if points[0] == "bar" else int(points[0])] -= sign
            for p in points[1:]:
                if p.endswith("*"):
                    b[int(p[:-1])] = 0
                    b[opp_bar] -= sign
            if points[-1] != "off":
                b[int(points[-1].rstrip("*"))] += sign
    return b


def test_notation_rebuilds_every_afterstate_of_random_positions():
    positions = R.random_positions(80, np.random.default_rng(4))
    pairs = 0
    for state, player in positions:
        board = np.array(state, dtype=np.int8)
        for dice in R.DICE_ROLLS:
            moves = legal_moves(board, dice, player)
            np.testing.assert_array_equal(np.stack([a for a, _ in moves]), R.afterstates(board, dice, player))
            texts = [text for _, text in moves]
            assert len(set(texts)) == len(texts)  # every legal move has its own text
            for after, text in moves:
                if text != "no move":
                    np.testing.assert_array_equal(apply_notation(board, text, player), after, err_msg=text)
                    parts = [re.sub(r"\(\d\)$", "", part).split("/") for part in text.split()]
                    # one checker's way is one part: never 24/23 23/17 for 24/17
                    assert not {p[0] for p in parts} & {p[-1].rstrip("*") for p in parts}, text
            pairs += 1
    assert pairs == 80 * 21


def test_drawn_board_shows_every_checker_and_the_counts():
    b = make_board({6: 7, 1: 1}, {19: 2}, bar0=1, bar1=3)
    text = draw_board(b)
    assert "X off  6" in text and "O off 10" in text and "X1" in text and "O3" in text
    assert " 7" in text  # a stack taller than 5 shows its count
    start = draw_board(B.initial_board())
    checkers = re.sub(r"[XO] off.*", "", start)  # without the off / pips labels
    assert checkers.count("X") == 15 and checkers.count("O") == 15 and start.count("pips 167") == 2


# ---------------------------------------------------------------- the terminal game
def scripted(answers):
    it = iter(answers)

    def input_fn(prompt):
        try:
            return next(it)
        except StopIteration:
            raise EOFError from None

    return input_fn


def test_bad_input_is_asked_again_and_q_quits():
    printed = []
    k = ask_choice(5, scripted(["x", "0", "6", " 3 "]), printed.append)
    assert k == 2 and len(printed) == 3
    assert "'x' is not a number" in printed[0] and "0 is out of range" in printed[1]
    assert ask_choice(5, scripted(["q"]), printed.append) is None
    assert ask_choice(5, scripted([]), printed.append) is None  # end of input


def test_a_scripted_game_shows_board_dice_moves_and_win_chance():
    out = []
    result = play_terminal(VNet(seed=0), seed=3, input_fn=scripted(["abc", "1", "2", "1", "q"]), print_fn=out.append)
    text = "\n".join(out)
    assert result is None and text.endswith("Game abandoned.")
    assert "Opening roll" in text and "rolls" in text and "  1) " in text and "'abc' is not a number" in text
    assert len(re.findall(r"your winning chance \d+ %", text)) >= 6  # after the human's and the net's moves


def test_a_whole_game_ends_with_the_points():
    out = []
    points = play_terminal(VNet(seed=0), seed=5, input_fn=lambda prompt: "1", print_fn=out.append)
    assert points in (-3, -2, -1, 1, 2, 3)
    assert re.search(r"(You win|The net wins) a (single game|gammon|backgammon)", out[-1])


# ---------------------------------------------------------------- the CLI
def test_cli_training_is_the_library_call_bit_for_bit(tmp_path):
    out = rlcourse_cli(
        "train",
        "td-gammon",
        "--games",
        "25",
        "--seed",
        "7",
        "--alpha",
        "0.05",
        "--lam",
        "0.6",
        "--out",
        str(tmp_path / "net.npz"),
        "--checkpoint-every",
        "10",
    )
    assert out.returncode == 0, out.stderr
    net = VNet(40, seed=7)
    train_self_play(net, 25, seed=7, alpha=0.05, lam=0.6, progress=False)
    np.testing.assert_array_equal(VNet.load(tmp_path / "net.npz").theta, net.theta)
    assert sorted(p.name for p in (tmp_path / "net_checkpoints").iterdir()) == ["td_gammon_10.npz", "td_gammon_20.npz"]
    assert '"games": 25' in out.stdout


def test_cli_training_continues_a_saved_net_as_a_further_stage(tmp_path):
    first = tmp_path / "first.npz"
    assert rlcourse_cli("train", "td-gammon", "--games", "10", "--seed", "7", "--out", str(first)).returncode == 0
    out = rlcourse_cli(
        "train",
        "td-gammon",
        "--init",
        str(first),
        "--games",
        "15",
        "--seed",
        "8",
        "--alpha",
        "0.02",
        "--out",
        str(tmp_path / "second.npz"),
    )
    assert out.returncode == 0, out.stderr
    net = VNet.load(first)
    train_self_play(net, 15, seed=8, alpha=0.02, lam=0.7, progress=False)
    np.testing.assert_array_equal(VNet.load(tmp_path / "second.npz").theta, net.theta)
    with np.load(tmp_path / "second.npz") as f:
        assert int(f["games"]) == 25 and list(f["stages"]) == [
            "10 games, seed 7, alpha 0.1, lambda 0.7",
            "15 games, seed 8, alpha 0.02, lambda 0.7",
        ]
    out = rlcourse_cli(
        "train",
        "td-gammon",
        "--init",
        str(tmp_path / "missing.npz"),
        "--games",
        "5",
        "--seed",
        "1",
        "--out",
        str(tmp_path / "x.npz"),
    )
    assert out.returncode == 2 and "is not a saved V-network" in out.stderr and "Traceback" not in out.stderr


def test_cli_training_rejects_bad_arguments(tmp_path):
    out = rlcourse_cli(
        "train",
        "td-gammon",
        "--games",
        "0",
        "--seed",
        "1",
        "--lam",
        "1.5",
        "--out",
        str(tmp_path / "nowhere" / "x.npz"),
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    for fragment in ("--games must be at least 1", "--lam must be in [0, 1]", "does not exist"):
        assert fragment in out.stderr
    out = rlcourse_cli("train", "td-gammon", "--games", "ten", "--seed", "1")
    assert out.returncode == 2 and "invalid int value" in out.stderr


def test_cli_play_quits_on_q_and_refuses_a_missing_net(tmp_path):
    VNet(seed=1).save(tmp_path / "net.npz")
    import subprocess

    from conftest import BIN, ROOT

    done = subprocess.run(
        [str(BIN / "rlcourse"), "play", "backgammon", "--net", str(tmp_path / "net.npz"), "--seed", "2"],
        input="seven\n99\nq\n",
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    assert "replay this game with --seed 2" in done.stdout and "Game abandoned." in done.stdout
    assert "+---" in done.stdout  # the board was drawn
    out = rlcourse_cli("play", "backgammon", "--net", str(tmp_path / "missing.npz"))
    assert out.returncode == 2 and "no network at" in out.stderr


# ---------------------------------------------------------------- commented game and the lecture's figures
def test_commented_game_scores_every_move_with_the_net():
    from rlcourse.backgammon.agents import RandomAgent
    from rlcourse.backgammon.play import commented_game, format_commented_game

    net = VNet(seed=0)
    game = commented_game(net, RandomAgent(), seed=2, net_player=1)
    assert [r["ply"] for r in game] == list(range(1, len(game) + 1))
    assert {r["who"] for r in game} == {"net", "opponent"}
    for r in game:
        assert 0 <= r["value"] <= 1 and r["move"] in notations(r["board"], r["dice"], r["player"])
        if r["who"] == "net":  # the net plays its own first choice
            assert r["best"][0] == (r["move"], r["value"])
    assert game[-1]["winner"] in (0, 1) and game[-1]["points"] in (1, 2, 3)
    text = format_commented_game(game, every=5)
    assert text.splitlines()[-1].endswith(f"after {len(game)} plies")


def test_lecture_figures_are_figures():
    from matplotlib.figure import Figure

    from rlcourse.backgammon import plots as P

    b = make_board({6: 7, 13: 2}, {19: 2}, bar0=1, bar1=3)
    figs = [
        P.plot_board(b),
        P.plot_encoding(b, 0),
        P.plot_trace_weights(),
        P.plot_learning_curve([0, 10, 20], [0.4, 0.9, 0.99], [0.1, 0.3, 0.5], [[0.3, 0.5]] * 3, [[0, 0.2]] * 3),
        P.plot_afterstate_values(["a", "b", "c"], [0.2, 0.7, 0.5], 1, player=0),
    ]
    assert all(isinstance(f, Figure) for f in figs)
    bars = figs[4].axes[0].patches
    assert [round(p.get_width(), 2) for p in bars] == [0.7, 0.5, 0.2]  # best first for X
    enc_axes = figs[1].axes
    assert enc_axes[1].images[0].get_array().shape == (4, 24)  # 4 units × 24 points per colour


def test_the_shipped_net_is_the_logged_one_and_plays_well():
    from rlcourse.backgammon.agents import NetAgent, PubevalAgent, RandomAgent
    from rlcourse.backgammon.evaluate import evaluate
    from rlcourse.backgammon.play import DEFAULT_NET

    with np.load(DEFAULT_NET) as f:
        assert (int(f["games"]), int(f["seed"]), float(f["alpha"]), float(f["lam"])) == (400000, 11, 0.02, 0.7)
        assert list(f["stages"]) == [
            "300000 games, seed 1, alpha 0.1, lambda 0.7",
            "100000 games, seed 11, alpha 0.02, lambda 0.7",
        ]
        assert f["curve_games"][0] == 0 and f["curve_games"][-1] == 400000
        assert f["curve_random"][-1] >= 0.99 and f["curve_pubeval"][-1] > 0.5
    net = VNet.load(DEFAULT_NET)
    assert net.n_hidden == 40
    # measured on these seeds: 100 % vs random, 58.7 % vs pubeval (the 5 000-game figures are in the benchmark)
    assert evaluate(NetAgent(net), RandomAgent(), 300, seed=21).win_rate >= 0.98
    assert evaluate(NetAgent(net), PubevalAgent(), 600, seed=22).win_rate >= 0.55
