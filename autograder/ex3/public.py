"""Public checks of ex3 (shipped to students). The references run here, in the checker's process."""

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
        return (
            "the last two units say whose turn it is: unit 196 = 1 if player 0 is to move, unit 197 = 1 if "
            "player 1 is to move (the other one 0)"
        )
    j = i % 98
    if j == 96:
        return (
            "the bar unit is n/2 for n checkers on that player's bar: player 0's bar is board[25], player 1's "
            "is -board[0]; units 96 and 97 are player 0's bar and off, 194 and 195 player 1's"
        )
    if j == 97:
        return (
            "the borne-off unit is n/15, with n = 15 minus that player's checkers on the points and on the bar "
            "(not n/2: that is the bar's scale)"
        )
    if j % 4 == 3:
        return "the fourth unit of a point is (n - 3)/2 for n > 3 checkers and 0 otherwise: 4 give 0.5, 15 give 6"
    return (
        "per point and colour the first three units are n >= 1, n >= 2, n >= 3 (1.0 or 0.0); player 0's "
        "checkers are the positive counts board[1..24], player 1's the negative ones, units 0-95 for player 0 "
        "and 98-193 for player 1, point p at 4(p - 1)"
    )


def expect_encoding(student, board: np.ndarray, player: int, call: str) -> None:
    """The student's encoding equals the reference, and the board is as it was (checked here, from the raw
    values the call returned and left in its board)."""
    raw = student.run("rlcourse.backgammon.check:encode_call", student_ref("encode"), board, player)
    got = raw["x"]
    want = encode(board, player)
    hint = "return a float array of shape (198,)"
    try:
        diff = np.flatnonzero(~np.isclose(np.asarray(got, dtype=float).reshape(want.shape), want, atol=1e-6))
        if diff.size:
            hint = f"the first wrong entry is {unit_name(int(diff[0]))}; {unit_hint(int(diff[0]))}"
    except (TypeError, ValueError):
        pass
    expect_array(got, want, call=call, atol=1e-6, rtol=1e-6, hint=hint)
    expect(
        np.array_equal(raw["board"], board),
        "encode changed the board it was given",
        call=call,
        hint="compute the units from the board without writing into it (take -board[0], do not negate in place)",
    )


@check("q1", "the initial position, either player to move")
def encode_initial(student):
    for player in (0, 1):
        expect_encoding(student, initial_board(), player, f"encode(initial_board(), player={player})")


@check("q1", "n = 1 ... 15 checkers on a point, both colours, either player to move", weight=2)
def encode_counts(student):
    for n in range(1, 16):
        board = make_board({6: n}, {19: 16 - n})
        player = n % 2
        expect_encoding(
            student,
            board,
            player,
            f"{n} checkers of player 0 on point 6 and {16 - n} of player 1 on "
            f"point 19, the others borne off, player {player} to move",
        )


@check("q1", "checkers on the bar and borne off")
def encode_bar_off(student):
    cases = [
        ({6: 5, 8: 3, 13: 4}, {19: 4, 17: 3, 12: 5}, 3, 3, 0),
        ({1: 2, 24: 2}, {20: 6, 3: 2}, 1, 5, 1),
        ({5: 3}, {}, 0, 2, 1),
    ]
    for p0, p1, bar0, bar1, player in cases:
        board = make_board(p0, p1, bar0, bar1)
        expect_encoding(
            student,
            board,
            player,
            f"points {p0} for player 0, {p1} for player 1, {bar0} checkers on "
            f"player 0's bar, {bar1} on player 1's, player {player} to move",
        )


# ---------------------------------------------------------------- q2 td_lambda_update

SHAPES = [(3, 4), (3,), (3,), (1,)]  # like [W1, b1, w2, b2] of a 4-3-1 network


def arrays(rng: np.random.Generator, scale: float = 1.0) -> list[np.ndarray]:
    return [scale * rng.normal(size=s) for s in SHAPES]


def update_case(seed: int, steps: int = 1, zero_traces: bool = False):
    rng = np.random.default_rng(seed)
    params, traces = arrays(rng), arrays(rng, 0.0 if zero_traces else 0.5)
    grads = [arrays(rng, 0.3) for _ in range(steps)]
    deltas = [float(d) for d in rng.normal(size=steps) * 0.5]
    return params, traces, grads, deltas


_UPDATE_HINT = (
    "first decay the traces and add the gradient, e = gamma * lam * e + grad (per array), then move the "
    "weights along the NEW traces, w = w + alpha * delta * e; return (new_params, new_traces)"
)


def update_call(student, params, traces, grads, delta, alpha, gamma, lam) -> dict:
    """One call of the student's td_lambda_update in its process; its raw result and the inputs after the call."""
    return student.run(
        "rlcourse.grading.probes:td_lambda_call",
        student_ref("td_lambda_update"),
        params,
        traces,
        grads,
        float(delta),
        alpha,
        gamma,
        lam,
    )


def expect_arrays_like(got, want: list[np.ndarray], what: str, call: str) -> list[np.ndarray]:
    """``got`` must be a list of arrays equal to ``want``; returns them as float arrays."""
    expect(
        isinstance(got, (list, tuple)) and len(got) == len(want),
        f"{what} must be a list of {len(want)} arrays (one per parameter array), it is {_shown(got)}",
        call=call,
        hint=_UPDATE_HINT,
    )
    for k, (g, w) in enumerate(zip(got, want)):
        expect_array(g, w, call=f"{call}: {what}[{k}]", hint=_UPDATE_HINT)
    return [np.asarray(g, dtype=float) for g in got]


def _shown(value) -> str:
    """A short picture of a returned value for a message."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}" if value.size > 6 else np.array2string(value, precision=4)
    if isinstance(value, (list, tuple)):
        return f"a {type(value).__name__} of length {len(value)}"
    return repr(value)


def expect_update(student, case, alpha, gamma, lam, call) -> list[dict]:
    """Every step of ``case`` equals the reference; each step is fed the student's previous (checked) result.
    Returns what each call left in its inputs."""
    params, traces, grads, deltas = case
    after = []
    for step, (g, d) in enumerate(zip(grads, deltas)):
        where = f"{call}, step {step + 1}" if len(deltas) > 1 else call
        want_p, want_e = td_lambda_update(params, traces, g, d, alpha, gamma, lam)
        got = update_call(student, params, traces, g, d, alpha, gamma, lam)
        result = got["result"]
        expect(
            isinstance(result, (tuple, list)) and len(result) == 2,
            f"td_lambda_update must return the pair (new_params, new_traces), it returned {_shown(result)}",
            call=where,
            hint=_UPDATE_HINT,
        )
        traces_next = expect_arrays_like(result[1], want_e, "new_traces", where)
        params = expect_arrays_like(result[0], want_p, "new_params", where)
        traces = traces_next
        after.append({name: got[name] for name in ("params", "traces", "grads")})
    return after


_SHAPE_TEXT = "parameter arrays of shapes (3, 4), (3,), (3,), (1,)"


@check("q2", "one step from non-zero traces", weight=2)
def update_one_step(student):
    expect_update(
        student,
        update_case(20),
        0.1,
        1.0,
        0.7,
        f"one step, {_SHAPE_TEXT}, traces not zero, alpha 0.1, gamma 1, lam 0.7",
    )


@check("q2", "the right step, and the inputs are not modified")
def update_pure(student):
    case = update_case(21)
    after = expect_update(student, case, 0.1, 0.9, 0.8, f"one step, {_SHAPE_TEXT}, alpha 0.1, gamma 0.9, lam 0.8")[0]
    sent = {"params": case[0], "traces": case[1], "grads": case[2][0]}
    modified = [
        name for name, arrays in sent.items() if any(not np.array_equal(a, b) for a, b in zip(after[name], arrays))
    ]
    expect(
        not modified,
        f"td_lambda_update changed its input lists {modified} in place",
        call=f"one step, {_SHAPE_TEXT}",
        hint="build new arrays, e.g. [gamma * lam * e + g for e, g in zip(traces, grads)]; `e *= ...` or "
        "`w += ...` write into the caller's arrays",
    )


@check("q2", "five steps in sequence, from zero traces", weight=2)
def update_sequence(student):
    expect_update(
        student,
        update_case(22, steps=5, zero_traces=True),
        0.05,
        1.0,
        0.9,
        f"5 steps, each fed the previous (new_params, new_traces), {_SHAPE_TEXT}, alpha 0.05, gamma 1, lam 0.9",
    )


# ---------------------------------------------------------------- q3 td_delta


@check("q3", "during the game: delta = V(s') - V(s)")
def delta_running(student):
    for v, v_next in ((0.5, 0.7), (0.8, 0.3)):
        expect_close(
            student.td_delta(v, v_next, 0.0, False),
            td_delta(v, v_next, 0.0, False),
            call=f"td_delta(v={v}, v_next={v_next}, outcome=0.0, terminated=False)",
            hint="gamma = 1 and no reward during the game: delta = v_next - v",
        )


@check("q3", "at the end: delta = outcome - V(s), nothing bootstrapped", weight=2)
def delta_terminal(student):
    for v, v_next, z in ((0.6, 0.9, 1.0), (0.6, 0.9, 0.0), (0.2, 0.4, 1.0)):
        expect_close(
            student.td_delta(v, v_next, z, True),
            td_delta(v, v_next, z, True),
            call=f"td_delta(v={v}, v_next={v_next}, outcome={z}, terminated=True)",
            hint="the game is over: there is no V(s') to bootstrap from, delta = outcome - v (whatever v_next is)",
        )


# ---------------------------------------------------------------- q4 choose_move


def expect_choice(student, values, player, call):
    raw = student.choose_move(np.asarray(values, dtype=np.float32), player)
    got = learning.as_index(raw)
    expect(
        got is not None,
        f"choose_move must return an int index, it returned {_shown(raw)}",
        call=call,
        hint="return int(np.argmax(values)) for player 0, int(np.argmin(values)) for player 1",
    )
    expect_equal(
        got,
        choose_move(np.asarray(values, dtype=np.float32), player),
        call=call,
        hint="V is the probability that player 0 wins: player 0 takes the afterstate of largest V "
        "(np.argmax), player 1 the one of smallest V (np.argmin); return an int index",
    )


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


def _disagreement_hint(d) -> str:
    """What to look at when the self-play loop met a wrong value of ``d.function``."""
    if d.function == "encode":
        try:
            got = np.asarray(d.got, dtype=float).reshape(198)
            i = int(np.flatnonzero(~np.isclose(got, d.expected, atol=1e-6))[0])
            return f"the first wrong entry is {unit_name(i)}: {unit_hint(i)}; q1's checks say more"
        except (TypeError, ValueError, IndexError):
            return "encode must return a float array of shape (198,); q1's checks say more"
    if d.function == "choose_move":
        return (
            "return the int index of the afterstate of largest V for player 0, of smallest V for player 1 "
            "(np.argmax / np.argmin); q4's checks say more"
        )
    if d.function == "td_delta":
        return "delta = outcome - v at the end of the game, v_next - v otherwise; q3's checks say more"
    return _UPDATE_HINT + "; q2's checks say more"


@check("q5", "your functions train a net that beats the random player")
def learns(student):
    cfg = learning.CONFIG
    call = (
        f"self-play TD(lambda) of VNet({cfg.n_hidden}, seed={cfg.net_seed}), alpha={cfg.alpha}, "
        f"lam={cfg.lam}, gamma={cfg.gamma}, with your four functions; evaluated every {cfg.chunk} games from "
        f"{cfg.first_evaluation} on by {cfg.eval_games} games of the library's greedy NetAgent against "
        "RandomAgent"
    )
    try:
        result = learning.learning_check(learning.StudentPieces(student), cfg)
    except learning.Disagreement as d:
        needs = (
            f"its {d.expected} to be those of the TD(lambda) step"
            if d.function == "td_lambda_update"
            else _shown(d.expected)
        )
        expect(
            False,
            f"during self-play ({d.where}) your {d.function} returned {_shown(d.got)}, TD-Gammon needs {needs}",
            call=d.call,
            hint=_disagreement_hint(d),
        )
    rates = ", ".join(f"{100 * r:.0f} % after {g}" for g, r in result.curve) or "no evaluation yet"
    expect(
        not result.out_of_time,
        f"training is too slow to finish in time: {result.games} games took {result.seconds:.0f} s, and the "
        f"check may need {cfg.max_games} games within {cfg.time_budget:.0f} s (win rates so far: {rates})",
        call=call,
        hint="encode runs for every afterstate of every move (about a thousand calls a game): keep "
        "it lean, one pass over the 24 points, no printing, imports or copies of the board per call",
    )
    expect(
        result.passed,
        f"the net won {rates} games against the random player ({result.seconds:.0f} s of "
        f"training); it needs {100 * cfg.threshold:.0f} % by {cfg.max_games} games (the reference functions "
        f"reach it after {learning.REFERENCE_GAMES} games over seeds)",
        call=call,
        hint="make q1-q4 pass first; then look at whose perspective V takes (player 0's) in encode and "
        "choose_move, and at the sign of delta",
    )
