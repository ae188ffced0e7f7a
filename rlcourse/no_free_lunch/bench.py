"""Benchmark of lecture part 5: two-point fits and no free lunch (RL example 1: rlcourse.inductive_bias.bench).

Exact results where they are exact: zero training error and exactly-zero constrained entries of
the three strong biases; the no-free-lunch average ½ as an exact Fraction over all 256 functions
on 3 bits and all 65 536 on 4 bits, for every learner; on each structured subset the learner whose
bias matches is the best. The full run also times the lecture notebook with nbclient.
"""

from __future__ import annotations

import time
from fractions import Fraction
from pathlib import Path

import numpy as np

from rlcourse.bench import Figure
from rlcourse.no_free_lunch import nfl
from rlcourse.no_free_lunch import two_point as tp

X_TRAIN = np.array([1.0, 2.0])
X_TEST = np.linspace(0.0, 4.0, 41)
WOLPERT = "NFL: exactly 1/2 (Wolpert 1996)"
SUBSET_WINNERS = {
    "nearly constant": "majority",
    "simple (≤2 literals)": "MLP (8 tanh)",
    "smooth": "nearest neighbour",
    "rough (parity-like)": "contrarian",
}


def _two_point_figures() -> list[Figure]:
    worst_train, nonzero = 0.0, 0
    for process in tp.PROCESSES.values():
        y = process(X_TRAIN)
        for bias in tp.BIASES:
            w = tp.fit_two_points(X_TRAIN, y, bias)
            worst_train = max(worst_train, float(np.max(np.abs(tp.predict(w, X_TRAIN) - y))))
            nonzero += int(np.count_nonzero(w[list(tp.CONSTRAINED[bias])]))
    figures = [
        Figure(
            "two-point fits, 3 biases × 3 origins: max training error",
            worst_train,
            "",
            "≤ 1e-12",
            "zero training error (lecture)",
            worst_train <= 1e-12,
        ),
        Figure("two-point fits: constrained entries that are not exactly 0", nonzero, "", "= 0", "", nonzero == 0),
    ]
    clean = tp.bias_test_errors(X_TRAIN, X_TEST)
    noisy = tp.bias_test_errors(X_TRAIN, X_TEST, noise=0.05, seed=0, n_repeats=200)
    for name, process in tp.PROCESSES.items():
        wrong = min(v for b, v in clean[name].items() if b != process.bias)
        figures.append(
            Figure(
                f"{name}: test MSE of the matching bias ({process.bias}), noise-free",
                clean[name][process.bias],
                "",
                "≈ 0",
                "",
                clean[name][process.bias] < 1e-20,
            )
        )
        figures.append(
            Figure(
                f"{name}: smallest test MSE of a wrong bias, noise-free",
                wrong,
                "",
                "> 0.01",
                "no free lunch: the wrong bias does not generalise",
                wrong > 0.01,
            )
        )
        best = min(noisy[name], key=noisy[name].get)
        figures.append(
            Figure(
                f"{name}: test MSE of the matching bias, noise σ=0.05 (200 repeats)",
                noisy[name][process.bias],
                "",
                f"smallest of the 3 (is: {best})",
                "",
                best == process.bias,
            )
        )
    decay = tp.PROCESSES["decay"]
    y = decay(X_TRAIN)
    weak = tp.mse(tp.fit_weak(X_TRAIN, y, ridge=0.0), X_TEST, decay(X_TEST))
    mask = tp.learn_mask(tp.fit_similar_problems("decay", np.linspace(0, 4, 15), n_problems=20, seed=0))
    l1 = tp.mse(tp.fit_l1(X_TRAIN, y, mask, lam=0.1), X_TEST, decay(X_TEST))
    xs, ys = tp.augment(X_TRAIN, y, [-0.2, -0.1, 0.1, 0.2])
    xm, ym = tp.augment_monotone(X_TRAIN, y, dx=1.0, drop=0.3)
    augmented = tp.mse(tp.fit_weak(np.r_[X_TRAIN, xs, xm], np.r_[y, ys, ym], ridge=1e-3), X_TEST, decay(X_TEST))
    figures += [
        Figure(
            "decay: test MSE of the weak (min-norm, 5-parameter) fit of 2 points",
            weak,
            "",
            "",
            "under-determined: arbitrary interpolant",
        ),
        Figure(
            "decay: learned mask penalises exactly w3, w4, w5",
            float(np.array_equal(mask, [0, 0, 1, 1, 1])),
            "",
            "= 1",
            "lecture: data scientist approach",
            bool(np.array_equal(mask, [0, 0, 1, 1, 1])),
        ),
        Figure("decay: test MSE of the L1 fit with the learned mask", l1, "", "≤ 1e-12", "", l1 <= 1e-12),
        Figure(
            "decay: test MSE of the 5-parameter fit on augmented data (shifts + monotone)",
            augmented,
            "",
            f"≤ 0.1 × weak ({0.1 * weak:.3f})",
            "lecture: augmentation lets us fit all 5",
            augmented <= 0.1 * weak,
        ),
    ]
    return figures


def _nfl_figures(quick: bool) -> list[Figure]:
    figures = []
    learners = nfl.standard_learners()
    sizes = (3,) if quick else (3, 4)
    for n_bits in sizes:
        train = nfl.default_train_inputs(n_bits)
        for name, learner in learners.items():
            start = time.perf_counter()
            average = nfl.nfl_average(learner, n_bits, train)
            seconds = time.perf_counter() - start
            figures.append(
                Figure(
                    f"n={n_bits}, all {2**2**n_bits} functions, {name}: mean off-training accuracy"
                    f" [{average}] ({seconds:.2f} s)",
                    float(average),
                    "",
                    "= 1/2 exactly",
                    WOLPERT,
                    average == Fraction(1, 2),
                )
            )
    if quick:
        return figures
    start = time.perf_counter()
    slowest = nfl.nfl_average(learners["MLP (8 tanh)"], 4, nfl.default_train_inputs(4))
    seconds = time.perf_counter() - start
    figures.append(
        Figure(
            "nfl_average, n=4 (65 536 functions), MLP learner: time",
            seconds,
            "s",
            "≤ 5",
            "brief: n = 4 runs in seconds",
            seconds <= 5 and slowest == Fraction(1, 2),
        )
    )

    def unbatched(train_x, train_y, test_x):  # a plain per-labeling learner, called 2^k times
        return np.full(len(test_x), int(2 * np.sum(train_y) > len(train_y)), dtype=np.uint8)

    start = time.perf_counter()
    average = nfl.nfl_average(unbatched, 4, nfl.default_train_inputs(4))
    seconds = time.perf_counter() - start
    figures.append(
        Figure(
            "nfl_average, n=4, unbatched python learner: time",
            seconds,
            "s",
            "≤ 5",
            "",
            seconds <= 5 and average == Fraction(1, 2),
        )
    )
    table = nfl.nfl_table(learners, 4, nfl.default_train_inputs(4), nfl.structured_subsets(4))
    for subset, winner in SUBSET_WINNERS.items():
        best_other = max((row[subset], name) for name, row in table.items() if name != winner)
        figures.append(
            Figure(
                f"n=4 subset '{subset}': accuracy of {winner} (best other: {best_other[1]} {float(best_other[0]):.3f})",
                float(table[winner][subset]),
                "",
                "≥ every other learner",
                "the matching bias wins",
                table[winner][subset] >= best_other[0],
            )
        )
    return figures


def notebook_figures(name: str) -> list[Figure]:
    """The time lecture ``name`` takes to execute with nbclient (goal ≤ 20 s)."""
    from rlcourse.notebooks import execute

    _, seconds = execute(Path(__file__).resolve().parents[2] / "lectures" / name)
    return [Figure(f"lecture {name} execution time (nbclient)", seconds, "s", "≤ 20", "", seconds <= 20)]


def run(quick: bool = False) -> list[Figure]:
    figures = _two_point_figures() + _nfl_figures(quick)
    if not quick:
        figures += notebook_figures("05_no_free_lunch.ipynb")
    return figures
