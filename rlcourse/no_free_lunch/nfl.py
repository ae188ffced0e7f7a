"""No free lunch by exhaustive enumeration: every boolean function on n bits, every learner → ½.

Inputs are the N = 2ⁿ bit vectors; a problem is a boolean function f: {0,1}ⁿ → {0,1}, i.e. one of
the 2^N labelings. A learner sees the labels of the training inputs and predicts the others. Its
off-training-set accuracy, averaged over all 2^N functions, is exactly ½ (Wolpert 1996):

    (1/2^N) Σ_f (1/|T̄|) Σ_{i ∉ T} [h_f(i) = f(i)] = ½,

because for any fixed training labels the test labels run through every pattern, half of which
agree with the prediction at each test input. A learner gains on some functions only by losing
on others: on a structured subset (e.g. smooth functions, :func:`smooth_functions`) the learner
whose bias matches wins, and pays for it on the rest.

Encoding: input i is the binary number of its bits, most significant bit first
(``all_inputs(n)[i]``); function f labels input i with bit i of the integer f
(``all_functions(n)[f, i] = (f >> i) & 1``).

A learner is a deterministic callable ``learner(train_x, train_y, test_x) -> predictions`` with
train_x of shape (k, n), train_y of shape (k,), test_x of shape (m, n) and 0/1 predictions of
shape (m,). A learner whose attribute ``batched`` is True instead takes train_y of shape (B, k)
(B labelings of the same training inputs) and returns (B, m); :func:`batched` marks one.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from fractions import Fraction

import numpy as np

Learner = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
MAX_BITS = 4  # 2^(2^5) = 4 294 967 296 functions would not fit in memory
ABSTAIN = 2  # a learner's "don't know": never a label, so never right (the theorem's ½ is for labels only)


def batched(learner: Learner) -> Learner:
    """Mark a learner as accepting a batch of labelings: train_y (B, k) → predictions (B, m)."""
    learner.batched = True  # type: ignore[attr-defined]
    return learner


def all_inputs(n_bits: int) -> np.ndarray:
    """The 2ⁿ inputs as bit rows, most significant bit first: shape (2ⁿ, n), dtype uint8."""
    if not 0 <= n_bits <= MAX_BITS:
        raise ValueError(f"n_bits must be in 0..{MAX_BITS}; got {n_bits}")
    index = np.arange(2**n_bits)
    return ((index[:, None] >> np.arange(n_bits - 1, -1, -1)) & 1).astype(np.uint8)


def all_functions(n_bits: int) -> np.ndarray:
    """Every boolean function on n bits as a labeling row: shape (2^(2ⁿ), 2ⁿ), entry [f, i] = bit i of f.

    n = 3: 256 functions of 8 inputs; n = 4: 65 536 functions of 16 inputs (1 MB).
    """
    if not 0 <= n_bits <= MAX_BITS:
        raise ValueError(f"n_bits must be in 0..{MAX_BITS} (2^(2^n) functions are enumerated); got {n_bits}")
    n_inputs = 2**n_bits
    codes = np.arange(2**n_inputs, dtype=np.int64)
    return ((codes[:, None] >> np.arange(n_inputs)) & 1).astype(np.uint8)


def train_indices(n_bits: int, train_inputs: Sequence[int] | np.ndarray) -> np.ndarray:
    """The training inputs as indices 0..2ⁿ−1, in the order given.

    ``train_inputs``: input indices (1-D ints, no repeats) or bit rows (shape (k, n), most
    significant bit first).
    """
    n_inputs = 2**n_bits
    inputs = np.asarray(train_inputs)
    if inputs.ndim == 2:
        if inputs.shape[1] != n_bits or not np.isin(inputs, (0, 1)).all():
            raise ValueError(f"bit-row training inputs must be 0/1 of shape (k, {n_bits}); got shape {inputs.shape}")
        inputs = inputs.astype(np.int64) @ (1 << np.arange(n_bits - 1, -1, -1))
    if inputs.ndim > 2:
        raise ValueError(f"training inputs must be indices (k,) or bit rows (k, n); got shape {inputs.shape}")
    inputs = inputs.ravel()
    if inputs.size and not np.issubdtype(inputs.dtype, np.integer):
        raise ValueError(f"training inputs must be integer indices; got dtype {inputs.dtype}")
    inputs = inputs.astype(np.int64)
    if np.any((inputs < 0) | (inputs >= n_inputs)):
        raise ValueError(f"training inputs must lie in 0..{n_inputs - 1}; got {inputs.tolist()}")
    if len(np.unique(inputs)) != len(inputs):
        raise ValueError(f"training inputs repeat: {inputs.tolist()}")
    return inputs


def train_mask(n_bits: int, train_inputs: Sequence[int] | np.ndarray) -> np.ndarray:
    """Boolean mask over the 2ⁿ inputs, True for the training set (see :func:`train_indices`)."""
    mask = np.zeros(2**n_bits, dtype=bool)
    mask[train_indices(n_bits, train_inputs)] = True
    return mask


def off_training_set_accuracy(
    predictions: np.ndarray, targets: np.ndarray, train_mask: np.ndarray
) -> Fraction | float | np.ndarray:
    """Accuracy over the inputs NOT in the training set: (1/|T̄|) Σ_{i ∉ T} [ŷ_i = y_i].

    Args:
        predictions, targets: shape (N,) over all inputs, or (F, N) for F problems at once.
        train_mask: shape (N,), True for the training inputs (they do not count).

    Returns:
        an exact ``Fraction`` when predictions and targets are integers or bools (a 1-D object
        array of Fractions for (F, N) inputs), else a float (array).
    """
    predictions = np.asarray(predictions)
    targets = np.asarray(targets)
    mask = np.asarray(train_mask)
    if mask.dtype != bool:
        if not np.isin(mask, (0, 1)).all():
            raise ValueError("train_mask must be a boolean mask over all inputs, not a list of indices")
        mask = mask.astype(bool)
    if predictions.shape != targets.shape or predictions.shape[-1:] != mask.shape:
        raise ValueError(
            f"predictions {predictions.shape} and targets {targets.shape} must have the "
            f"same shape, ending in the number of inputs of train_mask {mask.shape}"
        )
    n_test = int(np.sum(~mask))
    if n_test == 0:
        raise ValueError("every input is in the training set: there is no off-training-set input")
    correct = np.sum(predictions[..., ~mask] == targets[..., ~mask], axis=-1)
    exact = all(np.issubdtype(a.dtype, np.integer) or a.dtype == bool for a in (predictions, targets))
    if not exact:
        return correct / n_test
    if np.ndim(correct) == 0:
        return Fraction(int(correct), n_test)
    return np.array([Fraction(int(c), n_test) for c in np.ravel(correct)], dtype=object).reshape(np.shape(correct))


def predictions_per_function(
    learner: Learner,
    n_bits: int,
    train_inputs: Sequence[int] | np.ndarray,
    functions: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The learner's predictions on every input for every function: (predictions (F, N), mask (N,)).

    Training inputs keep their true labels in the returned predictions (they are not scored).
    A deterministic learner's predictions depend only on the training labels, so the learner is
    called once per distinct training labeling (at most 2^k, batched if it is marked so) and the
    result is gathered for all F functions.
    """
    train_idx = train_indices(n_bits, train_inputs)
    mask = train_mask(n_bits, train_idx)
    test_idx = np.flatnonzero(~mask)
    if test_idx.size == 0:
        raise ValueError("every input is in the training set: there is no off-training-set input")
    functions = all_functions(n_bits) if functions is None else np.asarray(functions, dtype=np.uint8)
    if functions.ndim != 2 or functions.shape[1] != 2**n_bits:
        raise ValueError(f"functions must have shape (F, {2**n_bits}); got {functions.shape}")
    inputs = all_inputs(n_bits)
    train_x, test_x = inputs[train_idx], inputs[test_idx]
    labelings, which = np.unique(functions[:, train_idx], axis=0, return_inverse=True)
    which = np.ravel(which)
    if getattr(learner, "batched", False):
        test_pred = np.asarray(learner(train_x, labelings, test_x))
    else:
        test_pred = np.stack([np.asarray(learner(train_x, y, test_x)) for y in labelings])
    test_pred = test_pred.reshape(len(labelings), len(test_idx))
    if not np.isin(test_pred, (0, 1, ABSTAIN)).all():
        raise ValueError(f"a learner must predict a label 0 or 1, or {ABSTAIN} where it abstains")
    predictions = functions.copy()
    predictions[:, test_idx] = test_pred.astype(np.uint8)[which]
    return predictions, mask


def off_training_set_correct(
    learner: Learner,
    n_bits: int,
    train_inputs: Sequence[int] | np.ndarray,
    functions: np.ndarray | None = None,
) -> tuple[np.ndarray, int]:
    """Number of correct off-training-set predictions for every function, and the number of test inputs."""
    functions = all_functions(n_bits) if functions is None else np.asarray(functions, dtype=np.uint8)
    predictions, mask = predictions_per_function(learner, n_bits, train_inputs, functions)
    correct = np.sum(predictions[:, ~mask] == functions[:, ~mask], axis=1)
    return correct, int(np.sum(~mask))


def nfl_average(
    learner: Learner,
    n_bits: int,
    train_inputs: Sequence[int] | np.ndarray,
    functions: np.ndarray | None = None,
) -> Fraction:
    """Off-training-set accuracy averaged over EVERY boolean function on n bits, as an exact Fraction.

        (1/2^N) Σ_f off_training_set_accuracy(h_f, f, T)    = ½ for every deterministic learner

    ``functions`` restricts the average to a subset (rows of :func:`all_functions`); then it is
    no longer ½ in general.
    """
    correct, n_test = off_training_set_correct(learner, n_bits, train_inputs, functions)
    if len(correct) == 0:
        raise ValueError("no functions to average over")
    return Fraction(int(correct.sum()), len(correct) * n_test)


# ---------------------------------------------------------------------------------------------
# Learners: each a different inductive bias.


def constant_learner(value: int = 0) -> Learner:
    """Predict ``value`` everywhere, whatever the data (the strongest, dumbest bias)."""

    @batched
    def learn(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray) -> np.ndarray:
        return np.full((np.shape(train_y)[0], len(test_x)), value, dtype=np.uint8)

    learn.__name__ = f"constant_{value}"
    return learn


@batched
def majority_learner(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray) -> np.ndarray:
    """Predict the majority training label everywhere (ties and an empty training set → 0)."""
    train_y = np.atleast_2d(train_y)
    ones = train_y.sum(axis=1)
    label = (2 * ones > train_y.shape[1]).astype(np.uint8)
    return np.repeat(label[:, None], len(test_x), axis=1)


@batched
def abstaining_learner(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray) -> np.ndarray:
    """The majority vote, but "don't know" (2, never a label) on the inputs whose last bit is 1: wrong on
    those for every function, so its average is ½ × the share of test inputs it answers, not ½ (the theorem
    speaks of learners that predict labels)."""
    guess = majority_learner(train_x, train_y, test_x)
    return np.where(np.asarray(test_x)[:, -1] == 1, ABSTAIN, guess).astype(np.uint8)


def _hamming(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a[:, None, :] != b[None, :, :], axis=-1)


@batched
def nearest_neighbour_learner(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray) -> np.ndarray:
    """1-nearest neighbour in Hamming distance: neighbouring inputs share labels (a smoothness bias).

    Several training inputs at the same smallest distance vote; a tied vote gives 0.
    """
    train_y = np.atleast_2d(train_y).astype(np.int64)
    if train_y.shape[1] == 0:
        return np.zeros((train_y.shape[0], len(test_x)), dtype=np.uint8)
    distance = _hamming(test_x, train_x)  # (m, k)
    nearest = (distance == distance.min(axis=1, keepdims=True)).astype(np.int64)
    votes_for_one = train_y @ nearest.T  # (B, m)
    return (2 * votes_for_one > nearest.sum(axis=1)).astype(np.uint8)


@batched
def contrarian_learner(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray) -> np.ndarray:
    """The opposite of the nearest neighbour: neighbours DISAGREE (a bias for rough, parity-like data)."""
    return 1 - nearest_neighbour_learner(train_x, train_y, test_x)


def mlp_learner(hidden: int = 8, steps: int = 300, lr: float = 0.05, seed: int = 0) -> Learner:
    """A small multilayer perceptron, n → hidden (tanh) → 1 (sigmoid), trained by full-batch Adam.

    Minimises the cross-entropy on the training points; predicts 1 where p > ½. All B labelings
    are trained at once as B independent networks with the same initial weights (numpy, no torch),
    so the learner is deterministic.
    """

    @batched
    def learn(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray) -> np.ndarray:
        train_y = np.atleast_2d(train_y).astype(float)
        n_nets, n_bits = train_y.shape[0], train_x.shape[1]
        rng = np.random.default_rng(seed)
        # Inputs in {−1, +1} so that no input vector is the zero vector.
        xtr, xte = 2.0 * train_x - 1.0, 2.0 * test_x - 1.0
        params = [
            np.repeat(p[None], n_nets, axis=0)
            for p in (
                rng.normal(0, 1 / np.sqrt(max(n_bits, 1)), (n_bits, hidden)),
                np.zeros(hidden),
                rng.normal(0, 1 / np.sqrt(hidden), hidden),
                np.zeros(()),
            )
        ]
        moments = [np.zeros_like(p) for p in params]
        squares = [np.zeros_like(p) for p in params]
        beta1, beta2, eps = 0.9, 0.999, 1e-8
        n_steps = steps if train_y.shape[1] else 0  # nothing to fit without training points
        for t in range(1, n_steps + 1):
            w1, b1, w2, b2 = params
            h = np.tanh(np.einsum("kn,bnh->bkh", xtr, w1) + b1[:, None, :])  # (B, k, hidden)
            logit = np.einsum("bkh,bh->bk", h, w2) + b2[:, None]
            g_logit = (1 / (1 + np.exp(-logit)) - train_y) / train_y.shape[1]  # ∂CE/∂logit
            g_h = g_logit[:, :, None] * w2[:, None, :] * (1 - h**2)
            grads = [
                np.einsum("kn,bkh->bnh", xtr, g_h),
                g_h.sum(axis=1),
                np.einsum("bkh,bk->bh", h, g_logit),
                g_logit.sum(axis=1),
            ]
            for p, g, m, v in zip(params, grads, moments, squares):
                m *= beta1
                m += (1 - beta1) * g
                v *= beta2
                v += (1 - beta2) * g**2
                p -= lr * (m / (1 - beta1**t)) / (np.sqrt(v / (1 - beta2**t)) + eps)
        w1, b1, w2, b2 = params
        h = np.tanh(np.einsum("mn,bnh->bmh", xte, w1) + b1[:, None, :])
        return (np.einsum("bmh,bh->bm", h, w2) + b2[:, None] > 0).astype(np.uint8)

    learn.__name__ = f"mlp_{hidden}"
    return learn


def standard_learners(seed: int = 0) -> dict[str, Learner]:
    """The learners compared side by side in the lecture and the benchmark."""
    return {
        "constant 0": constant_learner(0),
        "majority": majority_learner,
        "nearest neighbour": nearest_neighbour_learner,
        "contrarian": contrarian_learner,
        "MLP (8 tanh)": mlp_learner(seed=seed),
    }


# ---------------------------------------------------------------------------------------------
# Structured subsets of problems.


def boundary_size(functions: np.ndarray, n_bits: int) -> np.ndarray:
    """Number of edges of the n-cube (inputs differing in one bit) whose two ends have different labels.

    0 for a constant, 2ⁿ⁻¹ for a single-bit function x_j, n·2ⁿ⁻¹ (every edge) for parity.
    """
    functions = np.asarray(functions)
    index = np.arange(2**n_bits)
    cut = np.zeros(len(functions), dtype=np.int64)
    for bit in range(n_bits):
        lower = index[(index >> bit) & 1 == 0]  # each edge once, from its lower end
        cut += np.sum(functions[:, lower] != functions[:, lower | (1 << bit)], axis=1)
    return cut


def smooth_functions(n_bits: int, max_boundary: int | None = None) -> np.ndarray:
    """Mask over :func:`all_functions`: at most ``max_boundary`` label changes along cube edges.

    Default 2ⁿ⁻¹: at most as rough as a function of a single bit. Neighbouring inputs usually
    share the label (the bias of the nearest neighbour).
    """
    if max_boundary is None:
        max_boundary = 2 ** (n_bits - 1)
    return boundary_size(all_functions(n_bits), n_bits) <= max_boundary


def rough_functions(n_bits: int, min_boundary: int | None = None) -> np.ndarray:
    """Mask over :func:`all_functions`: at least ``min_boundary`` label changes along cube edges.

    Default (n − 1)·2ⁿ⁻¹: parity-like functions whose neighbours mostly disagree.
    """
    if min_boundary is None:
        min_boundary = (n_bits - 1) * 2 ** (n_bits - 1)
    return boundary_size(all_functions(n_bits), n_bits) >= min_boundary


def nearly_constant_functions(n_bits: int, max_exceptions: int = 1) -> np.ndarray:
    """Mask over :func:`all_functions`: one label everywhere except at ≤ ``max_exceptions`` inputs."""
    ones = all_functions(n_bits).sum(axis=1)
    return (ones <= max_exceptions) | (ones >= 2**n_bits - max_exceptions)


def simple_functions(n_bits: int, max_literals: int = 2) -> np.ndarray:
    """Mask over :func:`all_functions`: an AND or an OR of 1..``max_literals`` literals (x_j or ¬x_j).

    Low-complexity rules such as 'x1', '¬x2 ∧ x4', 'x1 ∨ x3': few relevant inputs and an
    axis-aligned boundary (n = 4: 56 functions).
    """
    inputs = all_inputs(n_bits).astype(bool)
    weights = np.int64(1) << np.arange(2**n_bits, dtype=np.int64)
    codes = set()
    for k in range(1, max_literals + 1):
        for bits in itertools.combinations(range(n_bits), k):
            for negated in itertools.product((False, True), repeat=k):
                literals = inputs[:, bits] ^ np.array(negated)
                for rule in (literals.all(axis=1), literals.any(axis=1)):
                    codes.add(int(weights[rule].sum()))
    mask = np.zeros(2 ** (2**n_bits), dtype=bool)
    mask[sorted(codes)] = True
    return mask


def structured_subsets(n_bits: int) -> dict[str, np.ndarray]:
    """The subsets compared in the lecture, each matching one learner's bias.

    nearly constant → majority; simple (≤ 2 literals) → MLP; smooth → nearest neighbour;
    rough (parity-like) → contrarian.
    """
    return {
        "nearly constant": nearly_constant_functions(n_bits),
        "simple (≤2 literals)": simple_functions(n_bits),
        "smooth": smooth_functions(n_bits),
        "rough (parity-like)": rough_functions(n_bits),
    }


def nfl_table(
    learners: dict[str, Learner],
    n_bits: int,
    train_inputs: Sequence[int] | np.ndarray,
    subsets: dict[str, np.ndarray] | None = None,
) -> dict[str, dict[str, Fraction]]:
    """Mean off-training-set accuracy of each learner (rows) on each set of functions (columns).

    ``subsets`` maps a name to a boolean mask over :func:`all_functions`; the column "all" (every
    function) is always included. Exact Fractions.
    """
    functions = all_functions(n_bits)
    subsets = {"all": np.ones(len(functions), dtype=bool), **(subsets or {})}
    table: dict[str, dict[str, Fraction]] = {}
    for name, learner in learners.items():
        correct, n_test = off_training_set_correct(learner, n_bits, train_inputs, functions)
        table[name] = {
            subset: Fraction(int(correct[selected].sum()), int(selected.sum()) * n_test)
            for subset, selected in subsets.items()
        }
    return table


def default_train_inputs(n_bits: int) -> list[int]:
    """The training set used in the lecture: inputs with at most one 1 or at least n − 1 ones.

    n = 3: [0, 1, 2, 4] (at most one 1; with n − 1 = 2 ones included nothing would be left);
    n = 4: [0, 1, 2, 4, 8, 7, 11, 13, 14, 15], tested on the six inputs with exactly two 1s.
    """
    ones = all_inputs(n_bits).sum(axis=1)
    low = [int(i) for i in np.flatnonzero(ones <= 1)]
    high = [int(i) for i in np.flatnonzero(ones >= n_bits - 1) if ones[i] > 1]
    chosen = low + high if len(low) + len(high) < 2**n_bits else low
    return chosen if len(chosen) < 2**n_bits else chosen[:-1]  # keep one input to test on
