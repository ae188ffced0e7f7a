"""Hidden checks of ex5 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

from fractions import Fraction

import numpy as np

from rlcourse.grading.checks import check, expect, expect_array, expect_equal, public_checks
from rlcourse.inductive_bias.sixteen_states import example1_features
from rlcourse.no_free_lunch.nfl import off_training_set_accuracy
from rlcourse.no_free_lunch.two_point import augment, fit_two_points, predict

_RNG_SEED = 500

_public = public_checks()  # the public module's helpers


def _strong_fit(got, x, y, bias, call):
    from rlcourse.no_free_lunch.two_point import CONSTRAINED

    shape = np.shape(got) if isinstance(got, (np.ndarray, list, tuple)) else None
    expect(shape == (5,), f"expected w of shape (5,), got {type(got).__name__}", call=call)
    got = np.asarray(got, dtype=float)
    expect(
        bool(np.all(got[list(CONSTRAINED[bias])] == 0.0)),
        f"the constrained entries of {bias!r} must be exactly 0; got w = {np.round(got, 4).tolist()}",
        call=call,
    )
    expect_array(predict(got, x), y, atol=1e-9, rtol=1e-9, call=call + ": the training error")
    expect_array(got, fit_two_points(x, y, bias), call=call)


# ---------------------------------------------------------------- q1


@check("q1", "random pairs of points, either order, every bias", weight=2)
def hidden_fit_random(student):
    rng = np.random.default_rng(_RNG_SEED)
    for k in range(6):
        x = rng.uniform(0.2, 4.0, 2)
        x = x if k % 2 == 0 else x[::-1]  # the second point may lie left of the first
        y = rng.uniform(0.3, 3.0, 2)
        for bias in ("exp", "line", "parabola"):
            _strong_fit(
                student.fit_two_points(x, y, bias),
                x,
                y,
                bias,
                f"fit_two_points(x={np.round(x, 4).tolist()}, y={np.round(y, 4).tolist()}, {bias!r})",
            )


@check("q1", "a growing exponential and one through negative values")
def hidden_fit_exp_signs(student):
    for x, y in (([0.0, 1.0], [1.0, 2.0]), ([1.0, 3.0], [-2.0, -0.5])):
        x, y = np.array(x), np.array(y)
        _strong_fit(
            student.fit_two_points(x, y, "exp"), x, y, "exp", f"fit_two_points(x={x.tolist()}, y={y.tolist()}, 'exp')"
        )


@check("q1", "a parabola through points on both sides of the origin")
def hidden_fit_parabola_negative_x(student):
    x, y = np.array([-1.0, 2.0]), np.array([3.0, 1.0])
    _strong_fit(
        student.fit_two_points(x, y, "parabola"), x, y, "parabola", "fit_two_points(x=[-1, 2], y=[3, 1], 'parabola')"
    )


# ---------------------------------------------------------------- q2


@check("q2", "a 2-D array of x and a growing exponential")
def hidden_predict_2d(student):
    w = np.array([-0.7, -0.4, 0.25, -1.1, 0.6])
    x = np.linspace(-2.0, 2.0, 12).reshape(3, 4)
    expect_array(student.predict(w, x), predict(w, x), call=f"predict(w={w.tolist()}, x of shape (3, 4))")


# ---------------------------------------------------------------- q3


def _same_points(got, x, y, shifts, call):
    want_x, want_y = augment(x, y, shifts)
    expect(
        isinstance(got, tuple) and len(got) == 2,
        f"expected a tuple (x_aug, y_aug), got {type(got).__name__}",
        call=call,
    )
    got_x, got_y = (np.asarray(v, dtype=float) for v in got)
    expect(
        got_x.shape == want_x.shape and got_y.shape == want_y.shape,
        f"expected shapes {want_x.shape}, got {got_x.shape} and {got_y.shape}",
        call=call,
    )
    order, want_order = np.lexsort((got_y, got_x)), np.lexsort((want_y, want_x))
    expect_array(
        np.stack([got_x[order], got_y[order]], 1),
        np.stack([want_x[want_order], want_y[want_order]], 1),
        call=call + " (points sorted by x)",
    )


@check("q3", "three points, three shifts without 0, and a single shift")
def hidden_augment(student):
    x, y = np.array([0.3, 1.1, 2.6]), np.array([1.7, 0.9, 0.3])
    for shifts in (np.array([-0.15, 0.05, 0.3]), np.array([0.5])):
        _same_points(
            student.augment(x, y, shifts),
            x,
            y,
            shifts,
            f"augment(x={x.tolist()}, y={y.tolist()}, shifts={shifts.tolist()})",
        )


@check("q3", "the right points, and the data given are not changed")
def hidden_augment_no_mutation(student):
    x, y, shifts = np.array([0.3, 1.1]), np.array([1.7, 0.9]), np.array([-0.1, 0.0, 0.1])
    got = student.augment(x, y, shifts)
    mutated = student.last_mutated
    _same_points(got, x, y, shifts, "augment(x=[0.3, 1.1], y=[1.7, 0.9], shifts=[-0.1, 0, 0.1])")
    expect(
        not mutated,
        f"augment changed its argument(s) {mutated} (0 = x, 1 = y, 2 = shifts)",
        call="augment(x, y, shifts=[-0.1, 0, 0.1])",
    )


# ---------------------------------------------------------------- q4


@check("q4", "16 inputs, the training inputs predicted wrongly", weight=2)
def hidden_accuracy_random(student):
    rng = np.random.default_rng(_RNG_SEED + 1)
    for k in range(4):
        targets = rng.integers(0, 2, 16)
        mask = rng.random(16) < 0.4
        predictions = np.where(mask, 1 - targets, rng.integers(0, 2, 16))  # every training input wrong
        expect_equal(
            student.off_training_set_accuracy(predictions, targets, mask),
            off_training_set_accuracy(predictions, targets, mask),
            call=f"random case {k}: 16 inputs, {int(mask.sum())} in the training set",
        )


@check("q4", "every training input right, every other wrong: accuracy 0")
def hidden_accuracy_zero(student):
    targets, mask = np.array([0, 1, 0, 1, 1]), np.array([True, False, False, True, False])
    predictions = np.where(mask, targets, 1 - targets)
    expect_equal(
        student.off_training_set_accuracy(predictions, targets, mask),
        Fraction(0),
        call="5 inputs, the 2 training inputs predicted right, the 3 others wrong",
    )


# ---------------------------------------------------------------- q5


def _nfl(student, learner, n_bits, train_inputs):
    _public.expect_nfl(student, learner, n_bits, train_inputs, exact_type=True)


@check("q5", "n = 4: all 65 536 functions, a learner abstaining on half the inputs", weight=2)
def hidden_nfl_four_bits(student):
    _nfl(student, "abstaining", 4, [0, 1, 2, 4, 8, 7, 11, 13, 14, 15])


@check("q5", "contrarian n = 2 with one training input; an MLP on n = 3; constant 1")
def hidden_nfl_other_learners(student):
    _nfl(student, "contrarian", 2, [1])
    _nfl(student, "mlp", 3, [0, 7])
    _nfl(student, "constant 1", 3, [6, 1, 3])


@check("q5", "a learner whose predictions (2) are never a label: the average is 0, not 1/2")
def hidden_nfl_never_right(student):
    # the theorem's 1/2 holds for learners that predict labels; returning 1/2 without scoring is not the average
    _nfl(student, "never right", 3, [0, 1, 2, 4])


# ---------------------------------------------------------------- q6


@check("q6", "every state, and z given independently of the state", weight=2)
def hidden_features_any_z(student):
    rng = np.random.default_rng(_RNG_SEED + 2)
    for state in range(16):
        z = float(rng.uniform(-1.0, 1.0))
        expect_array(
            student.example1_features(state, z),
            example1_features(state, z),
            call=f"example1_features(state={state}, z={z:.4f})",
        )


# ---------------------------------------------------------------- q7


@check("q7", "other seeds (8-15): faster than one-hot on 'climb', not on 'detour'")
def hidden_learning_other_seeds(student):
    got, call = _public.learning(student, tuple(range(8, 16)))
    e = got["episodes_to_learn"]
    expect(
        got["passed"],
        f"mean episodes to learn, your coding vs one-hot: climb {e['climb']['features']:.2f} vs "
        f"{e['climb']['one-hot']:.2f}, detour {e['detour']['features']:.2f} vs {e['detour']['one-hot']:.2f}",
        call=call,
    )


# ---------------------------------------------------------------- q8

_KEY = {"1": "ab", "2": "ac", "3": "acde", "4": "ab"}
_OPTIONS = {"1": "abc", "2": "abc", "3": "abcde", "4": "abcd"}


def _judged_right(student) -> int:
    """How many of the 16 statements the answer judges as the key does (chosen = true)."""
    got = student.quiz_answers()
    right = 0
    for quiz, letters in _OPTIONS.items():
        answer = got.get(quiz) if isinstance(got, dict) else None
        chosen = set(answer.replace(" ", "").lower()) if isinstance(answer, str) else set()
        right += sum((letter in chosen) == (letter in _KEY[quiz]) for letter in letters)
    return right


# The quiz pays for the statements judged right beyond what judging every statement of a quiz alike (all true,
# or none: "") gets at best, an equal part each; the checks name no statement, so feedback reveals no key.
_STATEMENTS = sum(len(letters) for letters in _OPTIONS.values())
_FREE = sum(max(len(_KEY[q]), len(letters) - len(_KEY[q])) for q, letters in _OPTIONS.items())


def _level(level):
    def item(student):
        right = _judged_right(student)
        expect(
            right >= level,
            f"{right} of {_STATEMENTS} statements judged right",
            call="quiz_answers()",
            hint="a statement is true or false on its own: give the letters of all the true ones",
        )

    return item


for _at_least in range(_FREE + 1, _STATEMENTS + 1):
    check("q8", f"at least {_at_least} of {_STATEMENTS} statements judged right")(_level(_at_least))
