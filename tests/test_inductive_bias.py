"""Tests of the no-free-lunch and two-point-fitting library (rlcourse.no_free_lunch.two_point, rlcourse.no_free_lunch.nfl)."""

from __future__ import annotations

import itertools
from fractions import Fraction

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from rlcourse.no_free_lunch.nfl import (
    all_functions,
    all_inputs,
    boundary_size,
    constant_learner,
    contrarian_learner,
    default_train_inputs,
    majority_learner,
    mlp_learner,
    nearest_neighbour_learner,
    nearly_constant_functions,
    nfl_average,
    nfl_table,
    off_training_set_accuracy,
    off_training_set_correct,
    rough_functions,
    simple_functions,
    smooth_functions,
    standard_learners,
    structured_subsets,
    train_mask,
)
from rlcourse.no_free_lunch.two_point import (
    BIASES,
    CONSTRAINED,
    PROCESSES,
    augment,
    augment_monotone,
    bias_test_errors,
    fit_l1,
    fit_similar_problems,
    fit_two_points,
    fit_weak,
    learn_mask,
    mse,
    opening_datasets,
    predict,
)

X_TRAIN = np.array([1.0, 2.0])
X_TEST = np.linspace(0.0, 4.0, 41)


# --------------------------------------------------------------------------- the five-parameter model


def test_predict_is_the_five_parameter_model_vectorised():
    w = np.array([2.0, np.log(2.0), 0.5, -1.0, 3.0])
    x = np.array([[0.0, 1.0], [2.0, -1.0]])
    expected = 2.0 * 2.0 ** (-x) + 0.5 * x**2 - x + 3.0
    np.testing.assert_allclose(predict(w, x), expected, rtol=1e-14)
    assert predict(w, x).shape == (2, 2)
    assert predict(w, 1.0).shape == ()
    with pytest.raises(ValueError, match="shape"):
        predict(np.ones(4), x)


@pytest.mark.parametrize("bias", BIASES)
@pytest.mark.parametrize("origin", list(PROCESSES))
def test_strong_bias_fits_two_points_exactly(origin, bias):
    y = PROCESSES[origin](X_TRAIN)
    w = fit_two_points(X_TRAIN, y, bias)
    assert w.shape == (5,)
    assert all(w[j] == 0.0 for j in CONSTRAINED[bias]), "constrained entries must be exactly zero"
    np.testing.assert_allclose(predict(w, X_TRAIN), y, rtol=0, atol=1e-14)


@pytest.mark.parametrize("origin", list(PROCESSES))
def test_the_matching_bias_recovers_the_law_and_generalises(origin):
    process = PROCESSES[origin]
    w = fit_two_points(X_TRAIN, process(X_TRAIN), process.bias)
    np.testing.assert_allclose(w, process.w, atol=1e-12)
    errors = bias_test_errors(X_TRAIN, X_TEST)[origin]
    assert errors[process.bias] < 1e-20
    assert all(errors[b] > 0.01 for b in BIASES if b != process.bias)


def test_exponential_fit_by_hand():
    # y = 3·exp(−0.5·x) through x = 0 and x = 2: w1 = 3, w2 = ln(3 / (3e^−1)) / 2 = 0.5.
    w = fit_two_points([0.0, 2.0], [3.0, 3.0 * np.exp(-1.0)], "exp")
    np.testing.assert_allclose(w, [3.0, 0.5, 0, 0, 0], atol=1e-14)
    # decreasing negative data is a negative exponential, also fine
    w = fit_two_points([1.0, 3.0], [-2.0, -1.0], "exp")
    np.testing.assert_allclose(predict(w, [1.0, 3.0]), [-2.0, -1.0], atol=1e-14)
    assert w[1] > 0


def test_parabola_through_origin_by_hand():
    # y = 2x − x²: through (1, 1) and (3, −3)
    w = fit_two_points([1.0, 3.0], [1.0, -3.0], "parabola")
    np.testing.assert_allclose(w, [0, 0, -1.0, 2.0, 0], atol=1e-14)
    assert predict(w, 0.0) == 0.0


@pytest.mark.parametrize(
    "x, y, bias, message",
    [
        ([1.0, 2.0], [1.0, 2.0], "cubic", "unknown bias"),
        ([1.0, 1.0], [1.0, 2.0], "line", "equal"),
        ([1.0, 2.0], [1.0, -2.0], "exp", "sign"),
        ([1.0, 2.0], [0.0, 2.0], "exp", "zero"),
        ([0.0, 2.0], [0.0, 2.0], "parabola", "x = 0"),
        ([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], "line", "exactly two points"),
        ([1.0, np.nan], [1.0, 2.0], "line", "finite"),
    ],
)
def test_impossible_fits_raise_clear_errors(x, y, bias, message):
    with pytest.raises(ValueError, match=message):
        fit_two_points(x, y, bias)


def test_weak_bias_interpolates_but_does_not_generalise():
    process = PROCESSES["decay"]
    y = process(X_TRAIN)
    w = fit_weak(X_TRAIN, y, ridge=0.0)
    np.testing.assert_allclose(predict(w, X_TRAIN), y, atol=1e-10)  # zero training error ...
    assert np.linalg.norm(w) < np.linalg.norm(process.w)  # ... the minimum-norm one ...
    assert mse(w, X_TEST, process(X_TEST)) > 0.1  # ... and it misses the law


@pytest.mark.parametrize("origin", list(PROCESSES))
def test_weak_bias_with_enough_data_fits_every_origin(origin):
    process = PROCESSES[origin]
    x = np.linspace(0.0, 4.0, 20)
    w = fit_weak(x, process(x))
    assert mse(w, x, process(x)) < 1e-8


def test_learned_mask_and_l1_fit_recover_decay_from_two_points():
    weights = fit_similar_problems("decay", np.linspace(0.0, 4.0, 15), n_problems=12, seed=1)
    mask = learn_mask(weights)
    np.testing.assert_array_equal(mask, [False, False, True, True, True])
    process = PROCESSES["decay"]
    w = fit_l1(X_TRAIN, process(X_TRAIN), mask, lam=0.1)
    np.testing.assert_array_equal(w[2:], 0.0)
    np.testing.assert_allclose(w, process.w, atol=1e-9)
    # the wrong mask (penalising the exponential) cannot do it
    wrong = fit_l1(X_TRAIN, process(X_TRAIN), [True, True, False, False, False], lam=0.1)
    assert mse(wrong, X_TEST, process(X_TEST)) > 100 * mse(w, X_TEST, process(X_TEST)) + 1e-3


def test_l1_without_penalty_is_least_squares():
    x = np.linspace(0.0, 4.0, 12)
    y = PROCESSES["projectile"](x)
    w = fit_l1(x, y, np.zeros(5), lam=1.0)
    assert mse(w, x, y) < 1e-10
    with pytest.raises(ValueError, match="mask"):
        fit_l1(x, y, np.zeros(4))


def test_augment_orders_by_shift_then_point():
    x_aug, y_aug = augment([1.0, 2.0], [5.0, 6.0], [-0.1, 0.0, 0.1])
    np.testing.assert_allclose(x_aug, [0.9, 1.9, 1.0, 2.0, 1.1, 2.1])
    np.testing.assert_array_equal(y_aug, [5.0, 6.0, 5.0, 6.0, 5.0, 6.0])
    x_aug, y_aug = augment(np.arange(3.0), np.arange(3.0) ** 2, np.array([10.0]))
    np.testing.assert_array_equal(x_aug, [10.0, 11.0, 12.0])
    np.testing.assert_array_equal(y_aug, [0.0, 1.0, 4.0])


def test_augmentation_enables_a_five_parameter_fit_that_generalises():
    process = PROCESSES["decay"]
    y = process(X_TRAIN)
    xs, ys = augment(X_TRAIN, y, [-0.2, -0.1, 0.1, 0.2])
    xm, ym = augment_monotone(X_TRAIN, y, dx=1.0, drop=0.3)
    np.testing.assert_allclose(xm, [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(ym, y.tolist() + y.tolist() + np.array([0.3, 0.3, -0.3, -0.3]))
    w = fit_weak(np.r_[X_TRAIN, xs, xm], np.r_[y, ys, ym], ridge=1e-3)
    weak = fit_weak(X_TRAIN, y, ridge=0.0)
    assert mse(w, X_TEST, process(X_TEST)) < 0.1 * mse(weak, X_TEST, process(X_TEST))


def test_noise_keeps_the_matching_bias_best():
    errors = bias_test_errors(X_TRAIN, X_TEST, noise=0.05, seed=3, n_repeats=50)
    for origin, process in PROCESSES.items():
        assert min(errors[origin], key=errors[origin].get) == process.bias


def test_opening_datasets_noise_is_where_it_does_not_look_like_it():
    data = opening_datasets(seed=0)
    a, b = data["A"], data["B"]
    np.testing.assert_allclose(a["y"], a["truth"](a["x"]), atol=1e-15)  # A: a rule, no noise
    assert np.std(b["y"] - b["truth"](b["x"])) > 0.02  # B: noisy
    line_a = np.polyfit(a["x"], a["y"], 1)
    assert np.std(a["y"] - np.polyval(line_a, a["x"])) > 0.5  # A looks like noise to a line


# --------------------------------------------------------------------------- no free lunch


def test_inputs_and_functions_encoding():
    inputs = all_inputs(3)
    np.testing.assert_array_equal(inputs[5], [1, 0, 1])
    np.testing.assert_array_equal(inputs[6], [1, 1, 0])
    functions = all_functions(3)
    assert functions.shape == (256, 8)
    assert len(np.unique(functions, axis=0)) == 256
    np.testing.assert_array_equal(functions[0b10010110], [0, 1, 1, 0, 1, 0, 0, 1])  # parity of 3 bits
    assert all_functions(4).shape == (65536, 16)
    with pytest.raises(ValueError):
        all_functions(5)


def test_off_training_set_accuracy_ignores_training_inputs():
    targets = np.array([1, 0, 1, 1])
    predictions = np.array([0, 0, 1, 0])
    mask = np.array([True, False, False, False])
    accuracy = off_training_set_accuracy(predictions, targets, mask)
    assert accuracy == Fraction(2, 3) and isinstance(accuracy, Fraction)
    assert off_training_set_accuracy(predictions.astype(bool), targets.astype(bool), mask) == Fraction(2, 3)
    assert off_training_set_accuracy(predictions.astype(float), targets, mask) == pytest.approx(2 / 3)
    batch = off_training_set_accuracy(np.stack([predictions, targets]), np.stack([targets, targets]), mask)
    assert list(batch) == [Fraction(2, 3), Fraction(1)]
    with pytest.raises(ValueError, match="every input"):
        off_training_set_accuracy(predictions, targets, np.ones(4, dtype=bool))
    with pytest.raises(ValueError, match="same shape"):
        off_training_set_accuracy(predictions, targets[:3], mask)


def test_train_inputs_as_indices_or_bit_rows():
    np.testing.assert_array_equal(train_mask(3, [0, 5]), [1, 0, 0, 0, 0, 1, 0, 0])
    np.testing.assert_array_equal(train_mask(3, [[0, 0, 0], [1, 0, 1]]), train_mask(3, [0, 5]))
    with pytest.raises(ValueError, match="repeat"):
        train_mask(3, [1, 1])
    with pytest.raises(ValueError, match="0..7"):
        train_mask(3, [8])


def _brute_force_average(learner, n_bits, train_inputs):
    """One learner call per function, exactly as the theorem is stated."""
    inputs, mask = all_inputs(n_bits), train_mask(n_bits, train_inputs)
    total = Fraction(0)
    for f in all_functions(n_bits):
        predictions = f.copy()
        predictions[~mask] = learner(inputs[mask], f[mask], inputs[~mask])[0]
        total += off_training_set_accuracy(predictions, f, mask)
    return total / 2 ** (2**n_bits)


@pytest.mark.parametrize(
    "name, n_bits, train",
    [("majority", 3, [0, 3, 6]), ("nearest neighbour", 3, [0, 3, 6]), ("MLP (8 tanh)", 2, [0, 3])],
)
def test_nfl_average_agrees_with_brute_force(name, n_bits, train):
    learner = standard_learners()[name]
    assert nfl_average(learner, n_bits, train) == _brute_force_average(learner, n_bits, train) == Fraction(1, 2)


@pytest.mark.parametrize("n_bits", [3, 4])
def test_every_learner_averages_exactly_one_half(n_bits):
    train = default_train_inputs(n_bits)
    for name, learner in standard_learners().items():
        average = nfl_average(learner, n_bits, train)
        assert average == Fraction(1, 2), name
        assert isinstance(average, Fraction)


def test_one_half_for_any_training_set_and_an_unbatched_learner():
    rng = np.random.default_rng(0)

    def lookup_table_learner(train_x, train_y, test_x):
        # an arbitrary deterministic rule: parity of the training labels xor the first test bit
        return (test_x[:, 0] + int(np.sum(train_y))) % 2

    for k in (0, 1, 4, 7):
        train = rng.choice(8, size=k, replace=False)
        assert nfl_average(lookup_table_learner, 3, train) == Fraction(1, 2)
        assert nfl_average(majority_learner, 3, train) == Fraction(1, 2)


def test_subsets_trade_gains_against_losses_exactly():
    n_bits, train = 3, default_train_inputs(3)
    functions = all_functions(n_bits)
    smooth = smooth_functions(n_bits)
    for learner in (nearest_neighbour_learner, majority_learner, constant_learner(1)):
        on = nfl_average(learner, n_bits, train, functions[smooth])
        off = nfl_average(learner, n_bits, train, functions[~smooth])
        assert (on * int(smooth.sum()) + off * int((~smooth).sum())) / len(functions) == Fraction(1, 2)
    # a constant guess on a set closed under f ↦ 1 − f is exactly at chance
    assert nfl_average(constant_learner(0), n_bits, train, functions[smooth]) == Fraction(1, 2)
    # the contrarian is the nearest neighbour's mirror image, function by function
    nn, _ = off_training_set_correct(nearest_neighbour_learner, n_bits, train)
    contra, n_test = off_training_set_correct(contrarian_learner, n_bits, train)
    np.testing.assert_array_equal(nn + contra, n_test)


def test_structured_subsets_by_hand():
    assert boundary_size(all_functions(3)[[0, 0b11110000, 0b10010110]], 3).tolist() == [0, 4, 12]
    assert simple_functions(4).sum() == 8 + 24 + 24  # literals, 2-literal ANDs and ORs
    assert nearly_constant_functions(4).sum() == 2 + 2 * 16
    assert rough_functions(3).sum() == smooth_functions(3).sum()  # f ↦ f xor parity swaps them
    assert smooth_functions(3)[0b11110000] and rough_functions(3)[0b10010110]


def test_the_matching_bias_wins_on_its_subset():
    n_bits = 4
    table = nfl_table(standard_learners(), n_bits, default_train_inputs(n_bits), structured_subsets(n_bits))
    winners = {
        "nearly constant": "majority",
        "simple (≤2 literals)": "MLP (8 tanh)",
        "smooth": "nearest neighbour",
        "rough (parity-like)": "contrarian",
    }
    for subset, winner in winners.items():
        best = max(table[learner][subset] for learner in table)
        assert table[winner][subset] == best, (subset, {k: float(v[subset]) for k, v in table.items()})
        assert best > Fraction(3, 4)
    assert all(row["all"] == Fraction(1, 2) for row in table.values())


def test_mlp_learner_fits_its_training_points_and_is_deterministic():
    inputs = all_inputs(3)
    labels = np.array([[0, 1, 1, 0], [1, 1, 1, 1]])
    learner = mlp_learner(seed=0)
    fit = learner(inputs[:4], labels, inputs[:4])
    np.testing.assert_array_equal(fit, labels)
    np.testing.assert_array_equal(learner(inputs[:4], labels, inputs[4:]), learner(inputs[:4], labels, inputs[4:]))


def test_plots_return_figures():
    from matplotlib.figure import Figure

    from rlcourse.no_free_lunch import plots

    fits = {b: fit_two_points(X_TRAIN, PROCESSES["decay"](X_TRAIN), b) for b in BIASES}
    table = nfl_table({"majority": majority_learner}, 3, [0, 1], {"smooth": smooth_functions(3)})
    counts, n_test = off_training_set_correct(majority_learner, 3, [0, 1])
    figures = [
        plots.plot_opening_datasets(opening_datasets(), reveal=True),
        plots.plot_two_point_fits(X_TRAIN, PROCESSES["decay"](X_TRAIN), fits, PROCESSES["decay"]),
        plots.plot_bias_errors(bias_test_errors(X_TRAIN, X_TEST)),
        plots.plot_augmentation(
            X_TRAIN,
            [1.0, 0.5],
            {"shifted": augment(X_TRAIN, [1.0, 0.5], [0.1])},
            {"weak": fit_weak(X_TRAIN, [1.0, 0.5])},
        ),
        plots.plot_nfl_table(table, 3),
        plots.plot_accuracy_distribution({"majority": counts}, n_test),
    ]
    assert all(isinstance(f, Figure) for f in figures)


def test_enumeration_of_parity_by_itertools_matches():
    # independent check of the input encoding: parity computed from itertools bit tuples
    parity = [sum(bits) % 2 for bits in itertools.product((0, 1), repeat=3)]
    code = sum(label << i for i, label in enumerate(parity))
    np.testing.assert_array_equal(all_functions(3)[code], parity)
