"""Public checks of ex5 (shipped to students). The references run here, in the checker's process."""

from fractions import Fraction

import numpy as np

from rlcourse.grading.checks import check, expect, expect_array, expect_close, expect_equal
from rlcourse.grading.probes import nfl_learners, recording_learner
from rlcourse.inductive_bias.sixteen_states import (
    CHECK_SEEDS,
    example1_features,
    example1_learning_check,
    feature_table,
)
from rlcourse.no_free_lunch.nfl import nfl_average, off_training_set_accuracy
from rlcourse.no_free_lunch.two_point import CONSTRAINED, PROCESSES, augment, fit_two_points, predict
from rlcourse.studentlib import InstructorOnly

X_TRAIN = np.array([0.5, 2.0])  # the two training points of the notebook


# ---------------------------------------------------------------- q1 fit_two_points


def expect_strong_fit(got, x, y, bias, call, hint):
    """Shape (5,), the bias's three entries exactly 0, zero training error, the unique reference fit."""
    shape = np.shape(got) if isinstance(got, (np.ndarray, list, tuple)) else None
    expect(
        shape == (5,),
        f"expected w of shape (5,), got {type(got).__name__}" + (f" of shape {shape}" if shape else ""),
        call=call,
        hint="return all five parameters (w1, w2, w3, w4, w5) as an array of shape (5,)",
    )
    got = np.asarray(got, dtype=float)
    fixed = list(CONSTRAINED[bias])
    expect(
        bool(np.all(got[fixed] == 0.0)),
        f"the bias {bias!r} fixes {', '.join(f'w{i + 1}' for i in fixed)} = 0 exactly, but you returned "
        f"w = {np.round(got, 4).tolist()}",
        call=call,
        hint=hint,
    )
    expect_array(
        predict(got, x),
        np.asarray(y, dtype=float),
        atol=1e-9,
        rtol=1e-9,
        call=call + ": the training error, predict(w, x) against y",
        hint=hint,
    )
    expect_array(got, fit_two_points(x, y, bias), call=call, hint=hint)


def _y(process, x=X_TRAIN):
    return PROCESSES[process](x)


@check("q1", "exponential decay through two points of a decay")
def fit_exp(student):
    y = _y("decay")
    expect_strong_fit(
        student.fit_two_points(X_TRAIN, y, "exp"),
        X_TRAIN,
        y,
        "exp",
        f"fit_two_points(x={X_TRAIN.tolist()}, y={np.round(y, 4).tolist()}, 'exp')",
        "y1/y2 = exp(-w2 x1)/exp(-w2 x2) = exp(w2 (x2 - x1)), so w2 = ln(y1/y2)/(x2 - x1) (mind the "
        "sign: a decaying curve has w2 > 0), then w1 = y1 exp(w2 x1)",
    )


@check("q1", "straight line through two points of a line")
def fit_line(student):
    y = _y("line")
    expect_strong_fit(
        student.fit_two_points(X_TRAIN, y, "line"),
        X_TRAIN,
        y,
        "line",
        f"fit_two_points(x={X_TRAIN.tolist()}, y={np.round(y, 4).tolist()}, 'line')",
        "y = w4 x + w5: slope w4 = (y2 - y1)/(x2 - x1), intercept w5 = y1 - w4 x1; w1 = w2 = w3 = 0",
    )


@check("q1", "parabola through the origin and two points of a projectile")
def fit_parabola(student):
    y = _y("projectile")
    expect_strong_fit(
        student.fit_two_points(X_TRAIN, y, "parabola"),
        X_TRAIN,
        y,
        "parabola",
        f"fit_two_points(x={X_TRAIN.tolist()}, y={np.round(y, 4).tolist()}, 'parabola')",
        "a parabola THROUGH THE ORIGIN, y = w3 x^2 + w4 x, has no intercept: w5 = 0 (and w1 = w2 = 0); "
        "solve the 2x2 system w3 x_n^2 + w4 x_n = y_n for w3 and w4",
    )


@check("q1", "each bias fits data of the other origins exactly too (zero training error is no merit)")
def fit_all_origins(student):
    for process in PROCESSES:
        y = _y(process)
        for bias in CONSTRAINED:
            expect_strong_fit(
                student.fit_two_points(X_TRAIN, y, bias),
                X_TRAIN,
                y,
                bias,
                f"fit_two_points(x={X_TRAIN.tolist()}, y from {process!r}, {bias!r})",
                "every strong bias leaves two free parameters, which two points determine exactly",
            )


# ---------------------------------------------------------------- q2 predict

W_ALL = np.array([1.5, 0.8, -0.3, 0.7, 0.2])


@check("q2", "all five terms, a vector of x")
def predict_vector(student):
    x = np.linspace(-1.0, 3.0, 7)
    expect_array(
        student.predict(W_ALL, x),
        predict(W_ALL, x),
        call=f"predict(w={W_ALL.tolist()}, x=linspace(-1, 3, 7))",
        hint="y = w1 exp(-w2 x) + w3 x^2 + w4 x + w5: the minus sign in the exponent, w3 with x^2, w4 with x",
    )


@check("q2", "a single x")
def predict_scalar(student):
    expect_close(
        student.predict(W_ALL, 1.25),
        float(predict(W_ALL, 1.25)),
        call=f"predict(w={W_ALL.tolist()}, x=1.25)",
        hint="with numpy operations (np.exp, **) the same code works for a number and for an array",
    )


# ---------------------------------------------------------------- q3 augment


def expect_same_points(got, x, y, shifts, call, hint):
    """(x_aug, y_aug) must be the reference's points in any order."""
    want_x, want_y = augment(x, y, shifts)
    expect(
        isinstance(got, tuple) and len(got) == 2,
        f"expected a tuple (x_aug, y_aug), got {type(got).__name__}",
        call=call,
        hint="return the pair (x_aug, y_aug) as a tuple",
    )
    got_x, got_y = (np.asarray(v, dtype=float) for v in got)
    expect(
        got_x.shape == want_x.shape and got_y.shape == want_y.shape,
        f"expected x_aug and y_aug of shape {want_x.shape} (len(shifts) * N), got {got_x.shape} and {got_y.shape}",
        call=call,
        hint=hint,
    )
    order, want_order = np.lexsort((got_y, got_x)), np.lexsort((want_y, want_x))
    expect_array(
        np.stack([got_x[order], got_y[order]], axis=1),
        np.stack([want_x[want_order], want_y[want_order]], axis=1),
        call=call + " (the points (x_aug, y_aug) sorted by x)",
        hint=hint,
    )


@check("q3", "three shifts of two points")
def augment_two(student):
    x, y, shifts = X_TRAIN, _y("decay"), np.array([-0.2, 0.0, 0.2])
    expect_same_points(
        student.augment(x, y, shifts),
        x,
        y,
        shifts,
        f"augment(x={x.tolist()}, y, shifts={shifts.tolist()})",
        "every shift s gives a copy (x + s, y): the inputs move, the targets stay unchanged",
    )


@check("q3", "as many shifts as points (a broadcasting trap)")
def augment_square(student):
    x, y, shifts = X_TRAIN, _y("decay"), np.array([-0.1, 0.1])
    expect_same_points(
        student.augment(x, y, shifts),
        x,
        y,
        shifts,
        f"augment(x={x.tolist()}, y, shifts={shifts.tolist()})",
        "x + shifts adds shift n to point n only; every shift must move every point: "
        "(shifts[:, None] + x[None, :]).ravel()",
    )


# ---------------------------------------------------------------- q4 off_training_set_accuracy


@check("q4", "training inputs do not count")
def accuracy_off_training(student):
    targets = np.array([0, 1, 1, 0, 1, 0, 0, 1])
    predictions = np.array([0, 1, 0, 0, 1, 1, 0, 1])  # right on every training input, 3 of 5 elsewhere
    mask = np.array([True, True, False, False, False, True, False, False])
    expect_equal(
        student.off_training_set_accuracy(predictions, targets, mask),
        off_training_set_accuracy(predictions, targets, mask),
        call=f"predictions={predictions.tolist()}, targets={targets.tolist()}, train_mask={mask.astype(int).tolist()}",
        hint="count only the inputs where train_mask is False, and divide by their number (5 here, not 8); "
        "return fractions.Fraction(correct, n_test)",
    )


@check("q4", "an exact Fraction")
def accuracy_fraction(student):
    targets, predictions = np.array([1, 1, 0, 0]), np.array([1, 0, 0, 1])
    mask = np.array([False, False, True, False])
    got = student.off_training_set_accuracy(predictions, targets, mask)
    expect(
        isinstance(got, Fraction),
        f"expected an exact fractions.Fraction, got {type(got).__name__} {got!r}",
        call="predictions=[1, 0, 0, 1], targets=[1, 1, 0, 0], train_mask=[0, 0, 1, 0]",
        hint="Fraction(int(number correct), int(number of off-training-set inputs)): 1/3 has no exact float",
    )
    expect_equal(got, Fraction(1, 3), call="predictions=[1, 0, 0, 1], targets=[1, 1, 0, 0], train_mask=[0, 0, 1, 0]")


# ---------------------------------------------------------------- q5 nfl_average


def nfl_run(student, learner, n_bits, train_inputs):
    """The student's nfl_average with a library learner that runs here: the student's code calls it back over the
    wire (once per distinct call), so the training labels it is shown are recorded where no answer cell reaches."""
    recorded, shown = recording_learner(learner, len(train_inputs))
    value = student.nfl_average(student.callback(recorded, pure=True), n_bits, list(train_inputs))
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(())[()]
    return {"value": value, "shown": np.array(shown, dtype=np.int8).reshape(len(shown), len(train_inputs))}


def distinct_labelings(shown, k) -> int:
    """How many distinct 0/1 training labelings of length k the learner was shown (rows of ``shown``)."""
    shown = np.asarray(shown)
    if shown.ndim != 2 or shown.shape[1] != k:
        return 0
    valid = shown[np.isin(shown, (0, 1)).all(axis=1)]
    return len(np.unique(valid, axis=0)) if k else min(len(valid), 1)


def expect_nfl(student, learner, n_bits, train_inputs, hint="", exact_type=False):
    """The student's average equals the exact reference (a Fraction, or a float within 1e-12; ``exact_type``: a
    Fraction only) and the learner was shown every one of the 2^k training labelings."""
    got = nfl_run(student, learner, n_bits, train_inputs)
    want = nfl_average(nfl_learners()[learner], n_bits, train_inputs)
    call = f"nfl_average({learner} learner, n_bits={n_bits}, train_inputs={list(train_inputs)})"
    value = got["value"]
    expect(
        isinstance(value, (int, float, Fraction, np.integer, np.floating)) and not isinstance(value, bool),
        f"expected a number, got a {type(value).__name__}",
        call=call,
        hint="return the average as a fractions.Fraction",
    )
    exact = value == want if isinstance(value, Fraction) else abs(float(value) - float(want)) <= 1e-12
    expect(
        exact,
        f"expected {want} (= {float(want):.6g}), got {value!r}",
        call=call,
        hint=hint
        or f"average the off-training-set accuracy over all 2^(2^n) = {2**2**n_bits} boolean "
        "functions (labelings of the 2^n inputs), counting only the inputs outside the training set",
    )
    k = len(train_inputs)
    seen = distinct_labelings(got["shown"], k)
    expect(
        seen == 2**k,
        f"the learner was shown {seen} distinct training labelings in {len(got['shown'])} calls; visiting "
        f"every function shows it all 2^{k} = {2**k}",
        call=call,
        hint="call learner(train_x, train_y, test_x) for the training labels of each function",
    )
    expect(
        not exact_type or isinstance(value, Fraction),
        f"expected a fractions.Fraction, got a {type(value).__name__} ({value!r})",
        call=call,
        hint="sum Fractions (start from Fraction(0)), not floats, and divide by the number of functions",
    )


@check("q5", "constant-0 learner, n = 3, the lecture's training set")
def nfl_constant(student):
    expect_nfl(
        student,
        "constant 0",
        3,
        [0, 1, 2, 4],
        hint="all 256 functions of 3 bits: range(2 ** 2 ** 3), not range(2 ** 3) and not one fewer; on each, "
        "the accuracy on the 4 inputs outside the training set",
    )


@check("q5", "nearest-neighbour learner, n = 3")
def nfl_nearest(student):
    expect_nfl(student, "nearest neighbour", 3, [0, 3, 5])


@check("q5", "a learner that abstains (predicts 2, never a label) where the last bit is 1", weight=2)
def nfl_abstaining(student):
    expect_nfl(
        student,
        "abstaining",
        3,
        [0, 1, 2, 4],
        hint="score each prediction against the function's label (prediction == f(x)): an abstention "
        "(2) is never right, so this learner averages below 1/2; compute the average, do not assume it",
    )


@check("q5", "returns an exact Fraction (and the right one)")
def nfl_exact(student):
    expect_nfl(student, "majority", 2, [0, 3], exact_type=True)


# ---------------------------------------------------------------- q6 example1_features


@check("q6", "the 18 entries at the bottom, middle and top of the board", weight=2)
def features_lecture(student):
    for state, z in ((0, -1.0), (5, -1 / 3), (10, 1 / 3), (15, 1.0)):
        expect_array(
            student.example1_features(state, z),
            example1_features(state, z),
            call=f"example1_features(state={state}, z={z:.4g})",
            hint="x_1..x_16 one-hot (entry `state`, counting from 0), x_17 = 0.5 * (z + 1) (keep the 1/2: "
            "x_17 runs from 0 at z = -1 to 1 at z = 1), x_18 = 0.1",
        )


# ---------------------------------------------------------------- q7 learning


def learning(student, seeds=CHECK_SEEDS):
    """:func:`example1_learning_check` run here, on the table of the student's coding (16 calls over the wire):
    the board, Q-learning, its random streams and the comparison never run in the student's process."""
    call = f"example1_learning_check(the table of your example1_features), seeds {seeds[0]}-{seeds[-1]}"
    try:
        table = feature_table(student.example1_features)
    except (ValueError, TypeError) as err:
        expect(
            False,
            f"the learning needs one finite feature vector per state, of one length: {err}",
            call=call,
            hint="example1_features(state, z) returns a numpy array of shape (18,) (check q6)",
        )
    # the learning here costs time and memory in proportion to the coding's length: the lecture's has 18 entries
    expect(
        table.shape == (17, 18),
        f"expected 18 features per state, got {table.shape[1]}",
        call=call,
        hint="example1_features(state, z) returns a numpy array of shape (18,) (check q6)",
    )
    with np.errstate(all="ignore"):  # a coding with large entries may overflow: it then learns nothing
        return example1_learning_check(table, seeds), call


def _episodes(got, task):
    e = got["episodes_to_learn"][task]
    return f"{task!r}: your coding {e['features']:.2f}, one-hot {e['one-hot']:.2f} episodes to learn (mean over seeds)"


@check("q7", "faster than one-hot where the bias is right ('climb')")
def learns_climb(student):
    got, call = learning(student)
    expect(
        got["faster_where_bias_right"],
        _episodes(got, "climb") + ": your coding should need fewer",
        call=call,
        hint="the shared entries x_17 and x_18 carry what is learnt in one state to all others; check q6",
    )


@check("q7", "not faster than one-hot where the bias is wrong ('detour'), while faster where it is right")
def no_gain_detour(student):
    got, call = learning(student)
    expect(
        got["faster_where_bias_right"],
        _episodes(got, "climb") + ": a coding that does not learn 'climb' faster "
        "than one-hot shows no bias at all, so its 'detour' result says nothing",
        call=call,
        hint="the shared entries x_17 and x_18 carry what is learnt in one state to all others; check q6",
    )
    expect(
        not got["faster_where_bias_wrong"],
        _episodes(got, "detour") + ": a coding with the lecture's bias should not beat one-hot where going up is wrong",
        call=call,
        hint="x_18 = 0.1, not 1: a large shared bias dominates the one-hot entries and changes what the coding assumes",
    )


# ---------------------------------------------------------------- q8 quiz

QUIZ_KEYS = ["1", "2", "3", "4"]
QUIZ_OPTIONS = {"1": "abc", "2": "abc", "3": "abcde", "4": "abcd"}


@check("q8", "answers are given in the right format (they earn points only when graded, with the hidden key)")
def quiz_format(student):
    got = student.quiz_answers()
    expect(
        isinstance(got, dict) and sorted(got) == QUIZ_KEYS,
        f"expected a dict with the keys {QUIZ_KEYS}, got {got!r}",
        call="quiz_answers()",
        hint='return e.g. {"1": "ab", "2": "c", "3": "", "4": "bd"}: for each quiz the letters of ALL true statements',
    )
    bad = {
        k: v
        for k, v in got.items()
        if not (isinstance(v, str) and set(v.replace(" ", "").lower()) <= set(QUIZ_OPTIONS[k]))
    }
    expect(
        not bad,
        f"each answer must be a string of the letters of that quiz ({QUIZ_OPTIONS}); not {bad}",
        call="quiz_answers()",
    )
    raise InstructorOnly("format ok; graded with the hidden key")  # a well-formed answer earns nothing by itself
