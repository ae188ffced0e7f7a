"""Public checks of ex3 (shipped to students). The references run here, in the checker's process."""
import time

import numpy as np

from rlcourse.backgammon import check as learning
from rlcourse.backgammon.board import initial_board, make_board
from rlcourse.backgammon.encoding import encode
from rlcourse.backgammon.vnet import choose_move, td_delta, td_lambda_update
from rlcourse.grading.checks import check, expect, expect_array, expect_close, expect_equal
from rlcourse.grading.wire import student_ref

# ---------------------------------------------------------------- q1 encode

_UNIT = ("n >= 1", "n >= 2", "n >= 3", "(n - 3)/2")


def unit_name(i: int) -> str:
    """What unit i of the 198 encodes."""
    if i >= 196:
        return f"unit {i} (player {i - 196} to move)"
    colour, j = divmod(i, 98)
    if j == 96:
        return f"unit {i} (player {colour}'s bar, n/2)"
    if j == 97:
        return f"unit {i} (player {colour}'s borne-off checkers, n/15)"
    return f"unit {i} (player {colour}, point {j // 4 + 1}, {_UNIT[j % 4]})"


def unit_hint(i: int) -> str:
    """The rule behind unit i, for a failure message."""
    if i >= 196:
        return ("the last two units say whose turn it is: unit 196 = 1 if player 0 is to move, unit 197 = 1 if "
                "player 1 is to move (the other one 0)")
    j = i % 98
    if j == 96:
        return ("the bar unit is n/2 for n checkers on that player's bar: player 0's bar is board[25], player 1's "
                "is -board[0]; units 96 and 97 are player 0's bar and off, 194 and 195 player 1's")
    if j == 97:
        return ("the borne-off unit is n/15, with n = 15 minus that player's checkers on the points and on the bar "
                "(not n/2: that is the bar's scale)")
    if j % 4 == 3:
        return "the fourth unit of a point is (n - 3)/2 for n > 3 checkers and 0 otherwise: 4 give 0.5, 15 give 6"
    return ("per point and colour the first three units are n >= 1, n >= 2, n >= 3 (1.0 or 0.0); player 0's "
            "checkers are the positive counts board[1..24], player 1's the negative ones, units 0-95 for player 0 "
            "and 98-193 for player 1, point p at 4(p - 1)")


def expect_encoding(student, board: np.ndarray, player: int, call: str) -> None:
    got = student.encode(board, player)
    want = encode(board, player)
    hint = "return a float array of shape (198,)"
    try:
        diff = np.flatnonzero(~np.isclose(np.asarray(got, dtype=float).reshape(want.shape), want, atol=1e-6))
        if diff.size:
            hint = f"the first wrong entry is {unit_name(int(diff[0]))}; {unit_hint(int(diff[0]))}"
    except (TypeError, ValueError):
        pass
    expect_array(got, want, call=call, atol=1e-6, rtol=1e-6, hint=hint)
    expect(not student.last_mutated, "encode changed the board it was given", call=call,
           hint="compute the units from the board without writing into it (take -board[0], do not negate in place)")


@check("q1", "the initial position, either player to move")
def encode_initial(student):
    for player in (0, 1):
        expect_encoding(student, initial_board(), player, f"encode(initial_board(), player={player})")


@check("q1", "n = 1 ... 15 checkers on a point, both colours, either player to move", weight=2)
def encode_counts(student):
    for n in range(1, 16):
        board = make_board({6: n}, {19: 16 - n})
        player = n % 2
        expect_encoding(student, board, player, f"{n} checkers of player 0 on point 6 and {16 - n} of player 1 on "
                                                f"point 19, the others borne off, player {player} to move")


@check("q1", "checkers on the bar and borne off")
def encode_bar_off(student):
    cases = [({6: 5, 8: 3, 13: 4}, {19: 4, 17: 3, 12: 5}, 3, 3, 0),
             ({1: 2, 24: 2}, {20: 6, 3: 2}, 1, 5, 1),
             ({5: 3}, {}, 0, 2, 1)]
    for p0, p1, bar0, bar1, player in cases:
        board = make_board(p0, p1, bar0, bar1)
        expect_encoding(student, board, player, f"points {p0} for player 0, {p1} for player 1, {bar0} checkers on "
                                                f"player 0's bar, {bar1} on player 1's, player {player} to move")


# ---------------------------------------------------------------- q2 td_lambda_update

SHAPES = [(3, 4), (3,), (3,), (1,)]   # like [W1, b1, w2, b2] of a 4-3-1 network


def arrays(rng: np.random.Generator, scale: float = 1.0) -> list[np.ndarray]:
    return [scale * rng.normal(size=s) for s in SHAPES]


def update_case(seed: int, steps: int = 1, zero_traces: bool = False):
    rng = np.random.default_rng(seed)
    params, traces = arrays(rng), arrays(rng, 0.0 if zero_traces else 0.5)
    grads = [arrays(rng, 0.3) for _ in range(steps)]
    deltas = [float(d) for d in rng.normal(size=steps) * 0.5]
    return params, traces, grads, deltas


def reference_trace(params, traces, grads, deltas, alpha, gamma, lam):
    out_p, out_e = [], []
    for g, d in zip(grads, deltas):
        params, traces = td_lambda_update(params, traces, g, d, alpha, gamma, lam)
        out_p.append(params)
        out_e.append(traces)
    return out_p, out_e


def run_update(student, case, alpha, gamma, lam):
    params, traces, grads, deltas = case
    return student.run("rlcourse.grading.probes:td_lambda_trace", student_ref("td_lambda_update"), params, traces,
                       grads, deltas, alpha, gamma, lam)


_UPDATE_HINT = ("first decay the traces and add the gradient, e = gamma * lam * e + grad (per array), then move the "
                "weights along the NEW traces, w = w + alpha * delta * e; return (new_params, new_traces)")


def expect_update(student, case, alpha, gamma, lam, call):
    got = run_update(student, case, alpha, gamma, lam)
    want_p, want_e = reference_trace(*case, alpha, gamma, lam)
    for step, (gp, ge, wp, we) in enumerate(zip(got["params"], got["traces"], want_p, want_e)):
        where = f"{call}, step {step + 1}" if len(want_p) > 1 else call
        for k, (g, w) in enumerate(zip(ge, we)):
            expect_array(g, w, call=f"{where}: new_traces[{k}]", hint=_UPDATE_HINT)
        for k, (g, w) in enumerate(zip(gp, wp)):
            expect_array(g, w, call=f"{where}: new_params[{k}]", hint=_UPDATE_HINT)
    return got


_SHAPE_TEXT = "parameter arrays of shapes (3, 4), (3,), (3,), (1,)"


@check("q2", "one step from non-zero traces", weight=2)
def update_one_step(student):
    expect_update(student, update_case(20), 0.1, 1.0, 0.7, f"one step, {_SHAPE_TEXT}, traces not zero, "
                                                          "alpha 0.1, gamma 1, lam 0.7")


@check("q2", "the inputs are not modified")
def update_pure(student):
    got = run_update(student, update_case(21), 0.1, 0.9, 0.8)
    expect(not got["modified"], f"td_lambda_update changed its input lists {got['modified']} in place",
           call=f"one step, {_SHAPE_TEXT}",
           hint="build new arrays, e.g. [gamma * lam * e + g for e, g in zip(traces, grads)]; `e *= ...` or "
                "`w += ...` write into the caller's arrays")


@check("q2", "five steps in sequence, from zero traces", weight=2)
def update_sequence(student):
    expect_update(student, update_case(22, steps=5, zero_traces=True), 0.05, 1.0, 0.9,
                  f"5 steps, each fed the previous (new_params, new_traces), {_SHAPE_TEXT}, alpha 0.05, gamma 1, "
                  "lam 0.9")


# ---------------------------------------------------------------- q3 td_delta

@check("q3", "during the game: delta = V(s') - V(s)")
def delta_running(student):
    for v, v_next in ((0.5, 0.7), (0.8, 0.3)):
        expect_close(student.td_delta(v, v_next, 0.0, False), td_delta(v, v_next, 0.0, False),
                     call=f"td_delta(v={v}, v_next={v_next}, outcome=0.0, terminated=False)",
                     hint="gamma = 1 and no reward during the game: delta = v_next - v")


@check("q3", "at the end: delta = outcome - V(s), nothing bootstrapped", weight=2)
def delta_terminal(student):
    for v, v_next, z in ((0.6, 0.9, 1.0), (0.6, 0.9, 0.0), (0.2, 0.4, 1.0)):
        expect_close(student.td_delta(v, v_next, z, True), td_delta(v, v_next, z, True),
                     call=f"td_delta(v={v}, v_next={v_next}, outcome={z}, terminated=True)",
                     hint="the game is over: there is no V(s') to bootstrap from, delta = outcome - v "
                          "(whatever v_next is)")


# ---------------------------------------------------------------- q4 choose_move

def as_index(got):
    """An integer index from the wire (a numpy integer arrives as an array of one element), or the value unchanged."""
    if isinstance(got, np.ndarray) and got.size == 1 and got.ndim <= 1 and got.dtype.kind in "iu":
        return int(got.reshape(()))
    return got


def expect_choice(student, values, player, call):
    got = as_index(student.choose_move(np.asarray(values, dtype=np.float32), player))
    expect_equal(got, choose_move(np.asarray(values, dtype=np.float32), player), call=call,
                 hint="V is the probability that player 0 wins: player 0 takes the afterstate of largest V "
                      "(np.argmax), player 1 the one of smallest V (np.argmin); return an int index")


@check("q4", "player 0 maximises V")
def choose_player0(student):
    expect_choice(student, [0.2, 0.9, 0.4, 0.7], 0, "choose_move([0.2, 0.9, 0.4, 0.7], player=0)")


@check("q4", "player 1 minimises V", weight=2)
def choose_player1(student):
    expect_choice(student, [0.2, 0.9, 0.1, 0.7], 1, "choose_move([0.2, 0.9, 0.1, 0.7], player=1)")


@check("q4", "ties: the first index, like np.argmax")
def choose_ties(student):
    expect_choice(student, [0.3, 0.8, 0.8, 0.1], 0, "choose_move([0.3, 0.8, 0.8, 0.1], player=0)")
    expect_choice(student, [0.5, 0.1, 0.9, 0.1], 1, "choose_move([0.5, 0.1, 0.9, 0.1], player=1)")


# ---------------------------------------------------------------- q5 learning

def train_and_evaluate(student, max_games: int = learning.MAX_GAMES) -> tuple[bool, list, float]:
    """Train chunk by chunk in the student's process, evaluate here; stop at the threshold, or with a
    message when the next chunk would not fit into the time budget."""
    theta, games, curve, seconds = None, 0, [], 0.0
    refs = [student_ref(name) for name in ("encode", "td_lambda_update", "td_delta", "choose_move")]
    start, last = time.monotonic(), 0.0
    while games < max_games:
        expect(time.monotonic() - start + last <= learning.TIME_BUDGET,
               f"training is too slow to finish in time: {games} games took {seconds:.0f} s "
               f"({games / max(seconds, 1e-9):.1f} games/s), and the check may need {max_games} games within "
               f"{learning.TIME_BUDGET:.0f} s", call="train_self_play with your four functions",
               hint="encode runs for every afterstate of every move (about a thousand calls a game): keep it lean, "
                    "one pass over the 24 points, no printing, imports or copies of the board per call")
        got = student.run("rlcourse.backgammon.check:train_chunk", *refs, theta, games, learning.CHUNK)
        last = got["seconds"]
        theta, games, seconds = got["theta"], got["games"], seconds + got["seconds"]
        expect(np.all(np.isfinite(theta)), f"after {games} games of self-play the network's parameters are not all "
               "finite", call="train_self_play with your four functions",
               hint="check the sign of delta and that the weights move by alpha * delta * e")
        if games >= learning.FIRST_EVALUATION:
            result = learning.evaluate_theta(theta)
            curve.append((games, result.win_rate))
            if result.win_rate >= learning.THRESHOLD:
                return True, curve, seconds
    return False, curve, seconds


@check("q5", "your functions train a net that beats the random player")
def learns(student):
    passed, curve, seconds = train_and_evaluate(student)
    rates = ", ".join(f"{100 * r:.0f} % after {g}" for g, r in curve)
    expect(passed, f"the net trained by self-play with your four functions won {rates} games against the random "
           f"player (over {learning.EVAL_GAMES} games each, {seconds:.0f} s of training); it needs "
           f"{100 * learning.THRESHOLD:.0f} % by {learning.MAX_GAMES} games",
           call=f"train_self_play(VNet({learning.N_HIDDEN}), alpha={learning.ALPHA}, lam={learning.LAMBDA}) in "
                f"chunks of {learning.CHUNK} games, evaluated with the library's greedy NetAgent",
           hint="make q1-q4 pass first; then look at whose perspective V takes (player 0's) in encode and "
                "choose_move, and at the sign of delta")
