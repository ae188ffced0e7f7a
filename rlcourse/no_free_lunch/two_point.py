"""Inductive bias with two data points: the lecture's five-parameter model and its fits.

    y = w1·exp(−w2·x) + w3·x² + w4·x + w5                      (w = (w1, w2, w3, w4, w5))

Five parameters for two points is under-determined (a *weak* bias): infinitely many w fit with zero
training error. A *strong* bias fixes three of them and leaves two, which two points determine:

    "exp"       exponential decay            w3 = w4 = w5 = 0    (radioactive decay)
    "line"      straight line                w1 = w2 = w3 = 0    (uniform motion)
    "parabola"  parabola through the origin  w1 = w2 = w5 = 0    (a bullet fired from the origin)

All three fit the two points exactly; only the one matching the data's origin generalises. Prior
knowledge enters (1) by a regularisation learned on many similar problems (:func:`learn_mask`,
:func:`fit_l1`), (2) by a law of physics (:func:`fit_two_points`), or (3) by data augmentation
(:func:`augment`, :func:`augment_monotone`), after which all five parameters can be fitted
(:func:`fit_weak`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

BIASES = ("exp", "line", "parabola")
PARAMETER_NAMES = ("w1", "w2", "w3", "w4", "w5")
# Entries each strong bias fixes to zero (0-based indices into w).
CONSTRAINED = {"exp": (2, 3, 4), "line": (0, 1, 2), "parabola": (0, 1, 4)}
# w2 values searched by the fits that treat w2 as free (the model is linear in the other four).
W2_GRID = np.linspace(-3.0, 3.0, 601)


def predict(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The five-parameter model y = w1·exp(−w2·x) + w3·x² + w4·x + w5, vectorised over x.

    Args:
        w: shape (5,).
        x: any shape; a Python float gives a 0-d array.

    Returns:
        y of the shape of x.
    """
    w = np.asarray(w, dtype=float)
    if w.shape != (5,):
        raise ValueError(f"w must have shape (5,) = (w1, w2, w3, w4, w5); got shape {w.shape}")
    x = np.asarray(x, dtype=float)
    w1, w2, w3, w4, w5 = w
    return w1 * np.exp(-w2 * x) + w3 * x**2 + w4 * x + w5


def _two_points(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != (2,) or y.shape != (2,):
        raise ValueError(f"need exactly two points: got {x.size} x values and {y.size} y values")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError(f"x and y must be finite; got x={x.tolist()}, y={y.tolist()}")
    if x[0] == x[1]:
        raise ValueError(
            f"the two x values are equal (x={x.tolist()}): no two-parameter curve of "
            "this model passes through two different y at one x, and equal y leave it "
            "under-determined"
        )
    return x, y


def fit_two_points(x: np.ndarray, y: np.ndarray, bias: str) -> np.ndarray:
    """Exact two-point fit under a strong inductive bias; the three constrained entries are exactly 0.

    exp:       y = w1·exp(−w2·x)   →  w2 = ln(y1/y2)/(x2 − x1),  w1 = y1·exp(w2·x1)
    line:      y = w4·x + w5       →  w4 = (y2 − y1)/(x2 − x1),  w5 = y1 − w4·x1
    parabola:  y = w3·x² + w4·x    →  y/x = w3·x + w4 is a line through (x1, y1/x1), (x2, y2/x2)

    Args:
        x, y: the two training points, each of shape (2,).
        bias: "exp", "line" or "parabola".

    Returns:
        w, shape (5,), with zero training error (up to floating-point rounding).

    Raises:
        ValueError: unknown bias; not two finite points; equal x; for "exp" targets of different
            sign or a zero target (no exponential passes through them); for "parabola" a point at
            x = 0 (a parabola through the origin has y = 0 there, and the other point alone does
            not determine two parameters).
    """
    if bias not in BIASES:
        raise ValueError(f"unknown bias {bias!r}; choose one of {', '.join(map(repr, BIASES))}")
    (x1, x2), (y1, y2) = _two_points(x, y)
    w = np.zeros(5)
    if bias == "exp":
        if y1 * y2 <= 0:
            raise ValueError(
                f"an exponential w1·exp(−w2·x) never changes sign and is never zero: "
                f"it cannot pass through y={[y1, y2]} (need two targets of the same "
                "sign, both non-zero)"
            )
        w[1] = np.log(y1 / y2) / (x2 - x1)
        w[0] = y1 * np.exp(w[1] * x1)
    elif bias == "line":
        w[3] = (y2 - y1) / (x2 - x1)
        w[4] = y1 - w[3] * x1
    else:  # parabola through the origin
        if x1 == 0 or x2 == 0:
            raise ValueError(
                f"a parabola through the origin has y = 0 at x = 0, so a point at "
                f"x = 0 gives no information about w3, w4 (x={[x1, x2]}); choose two "
                "non-zero x"
            )
        s1, s2 = y1 / x1, y2 / x2
        w[2] = (s2 - s1) / (x2 - x1)
        w[3] = s1 - w[2] * x1
    return w


def _design(x: np.ndarray, w2: np.ndarray) -> np.ndarray:
    """Columns of the model that is linear once w2 is fixed: [exp(−w2·x), x², x, 1], shape (G, N, 4)."""
    x = np.asarray(x, dtype=float)
    w2 = np.atleast_1d(np.asarray(w2, dtype=float))
    ones = np.ones((len(w2), len(x)))
    return np.stack([np.exp(-np.outer(w2, x)), ones * x**2, ones * x, ones], axis=-1)


def _assemble(w2: float, coef: np.ndarray) -> np.ndarray:
    return np.array([coef[0], w2, coef[1], coef[2], coef[3]])


def fit_weak(x: np.ndarray, y: np.ndarray, ridge: float = 1e-6, w2_grid: np.ndarray = W2_GRID) -> np.ndarray:
    """All five parameters by (ridge-stabilised) least squares: the weak inductive bias.

        J(w) = ½ Σ_n (y_n − f(x_n; w))² + ½ ρ ‖w‖²

    For each w2 on the grid the model is linear in c = (w1, w3, w4, w5) with columns
    A = [exp(−w2·x), x², x, 1], so c = (AᵀA + ρI)⁻¹ Aᵀ y; the grid value of smallest J wins.
    With ρ → 0 this is the minimum-norm least-squares fit. ρ > 0 matters: for small w2,
    exp(−w2·x) ≈ 1 − w2·x + ½w2²x² is almost a combination of the other columns, and plain least
    squares then buys a tiny residual with huge cancelling coefficients.

    With two points every w2 fits exactly and the weak bias picks an arbitrary (small-norm)
    interpolant; with augmented or many noisy points it is the ordinary five-parameter fit.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape or x.size == 0:
        raise ValueError(f"x and y must be non-empty and of equal length; got {x.size} and {y.size}")
    if ridge < 0:
        raise ValueError(f"ridge must be >= 0; got {ridge}")
    w2_grid = np.asarray(w2_grid, dtype=float)
    design = _design(x, w2_grid)  # (G, N, 4)
    gram = np.einsum("gni,gnj->gij", design, design) + ridge * np.eye(4)
    rhs = np.einsum("gni,n->gi", design, y)
    if ridge > 0:
        coef = np.linalg.solve(gram, rhs[..., None])[..., 0]  # (G, 4)
    else:
        coef = np.einsum("gkn,n->gk", np.linalg.pinv(design), y)  # minimum-norm solutions
    residual = np.sum((np.einsum("gnk,gk->gn", design, coef) - y) ** 2, axis=1)
    objective = 0.5 * residual + 0.5 * ridge * (np.sum(coef**2, axis=1) + w2_grid**2)
    if ridge == 0:  # exact ties (two points): the smallest ‖w‖ among the best residuals
        tied = residual <= residual.min() + 1e-9 * (1.0 + np.sum(y**2))
        objective = np.where(tied, np.sum(coef**2, axis=1) + w2_grid**2, np.inf)
    best = int(np.argmin(objective))
    return _assemble(w2_grid[best], coef[best])


def fit_l1(
    x: np.ndarray,
    y: np.ndarray,
    mask: np.ndarray,
    lam: float = 0.1,
    w2_grid: np.ndarray = W2_GRID,
) -> np.ndarray:
    """L1-regularised five-parameter fit that penalises only the masked parameters.

        J(w) = ½ Σ_n (y_n − f(x_n; w))² + λ Σ_j m_j |w_j|

    The data scientist's transfer: penalise (m_j = 1) the parameters that were ≈ 0 on many similar
    problems (see :func:`learn_mask`), leave the others free. For each w2 on the grid the problem is a
    lasso in c = (w1, w3, w4, w5), solved exactly: on the face where each penalised c_j is 0, > 0 or
    < 0 (sign s_j), J is quadratic with stationary point (AᵀA)_SS c_S = (Aᵀy)_S − λ m_S s_S; the
    optimum is one of these ≤ 3⁴ points, so the smallest J among them is the lasso minimum (a
    coordinate-descent solver crawls here, the columns being nearly collinear for small w2).
    The grid value of smallest J wins.

    Args:
        mask: shape (5,), bool or 0/1: which of w1..w5 carry the L1 penalty.
        lam: λ ≥ 0.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    mask = np.asarray(mask, dtype=float).ravel()
    if mask.shape != (5,):
        raise ValueError(f"mask must have one entry per parameter w1..w5 (shape (5,)); got {mask.shape}")
    if x.shape != y.shape or x.size == 0:
        raise ValueError(f"x and y must be non-empty and of equal length; got {x.size} and {y.size}")
    if lam < 0:
        raise ValueError(f"lam must be >= 0; got {lam}")
    w2_grid = np.asarray(w2_grid, dtype=float)
    design = _design(x, w2_grid)  # (G, N, 4)
    gram = np.einsum("gni,gnj->gij", design, design)  # (G, 4, 4)
    rhs = np.einsum("gni,n->gi", design, y)  # (G, 4)
    penalty = lam * mask[[0, 2, 3, 4]]  # per linear coefficient
    # Each penalised coefficient is 0, positive or negative on the optimum's face; free ones are free.
    choices = [(1.0,) if penalty[j] == 0 else (0.0, 1.0, -1.0) for j in range(4)]
    best_j = np.full(len(w2_grid), np.inf)
    best_c = np.zeros((len(w2_grid), 4))
    for signs in itertools.product(*choices):
        signs = np.array(signs)
        active = np.flatnonzero(signs != 0)
        coef = np.zeros((len(w2_grid), 4))
        if active.size:
            sub = gram[:, active[:, None], active[None, :]]
            target = rhs[:, active] - penalty[active] * np.where(penalty[active] > 0, signs[active], 0.0)
            # A whisper of ridge keeps the singular faces (fewer points than coefficients) solvable;
            # it tends to their minimum-norm stationary point.
            jitter = 1e-12 * np.trace(sub, axis1=1, axis2=2)[:, None, None] * np.eye(active.size)
            coef[:, active] = np.linalg.solve(sub + jitter, target[..., None])[..., 0]
        residual = np.einsum("gnk,gk->gn", design, coef) - y
        objective = 0.5 * np.sum(residual**2, axis=1) + np.abs(coef) @ penalty
        better = objective < best_j
        best_j = np.where(better, objective, best_j)
        best_c[better] = coef[better]
    best_j = best_j + lam * mask[1] * np.abs(w2_grid)
    best = int(np.argmin(best_j))
    return _assemble(w2_grid[best], best_c[best])


def learn_mask(weights: np.ndarray, threshold: float = 0.05) -> np.ndarray:
    """Which parameters to penalise, learned from five-parameter fits of many similar problems.

    m_j = median_p |w_pj| < threshold: a parameter that was (close to) zero on the similar problems
    gets the L1 penalty. ``weights`` has shape (P, 5), e.g. from :func:`fit_similar_problems`.
    """
    weights = np.asarray(weights, dtype=float)
    if weights.ndim != 2 or weights.shape[1] != 5:
        raise ValueError(f"weights must have shape (P, 5); got {weights.shape}")
    return np.median(np.abs(weights), axis=0) < threshold


def augment(x: np.ndarray, y: np.ndarray, shifts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shifted copies of the data with unchanged targets: (x + s, y) for every shift s.

    Ordering: for each shift in the order given, all points in the order given, i.e.
    ``x_aug[i·N + n] = x[n] + shifts[i]`` and ``y_aug[i·N + n] = y[n]``. Include 0 in ``shifts`` to
    keep the original points.

    Returns:
        (x_aug, y_aug), each of shape (len(shifts)·N,).
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    shifts = np.asarray(shifts, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y must have equal length; got {x.size} and {y.size}")
    x_aug = (shifts[:, None] + x[None, :]).ravel()
    y_aug = np.tile(y, len(shifts))
    return x_aug, y_aug


def augment_monotone(x: np.ndarray, y: np.ndarray, dx: float, drop: float) -> tuple[np.ndarray, np.ndarray]:
    """Pseudo-points that say 'y only goes down': (x − dx, y + drop) and (x + dx, y − drop) per point.

    The lecture's second augmentation (orange points): we do not know the curve, but we believe it
    decreases monotonically. Ordering: all left points, then all right points (each in data order).
    Combine with the data itself, e.g. ``np.concatenate([x, xl])``.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y must have equal length; got {x.size} and {y.size}")
    return np.concatenate([x - dx, x + dx]), np.concatenate([y + drop, y - drop])


def is_monotone_decreasing(w: np.ndarray, x: np.ndarray) -> bool:
    """Whether the fitted curve never increases along the (sorted) points x."""
    return bool(np.all(np.diff(predict(w, np.sort(np.asarray(x, dtype=float)))) <= 1e-12))


def mse(w: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """Mean squared error (1/N) Σ_n (y_n − f(x_n; w))²."""
    return float(np.mean((predict(w, x) - np.asarray(y, dtype=float)) ** 2))


# ---------------------------------------------------------------------------------------------
# Data-generating processes: where the two points come from.


@dataclass(frozen=True)
class Process:
    """A data origin: its true parameters, the strong bias that matches it, and a noise level."""

    name: str
    w: tuple[float, float, float, float, float]
    bias: str
    description: str
    x_range: tuple[float, float] = (0.0, 4.0)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Noise-free y(x)."""
        return predict(np.array(self.w), x)

    def sample(self, x: np.ndarray, noise: float, rng: np.random.Generator) -> np.ndarray:
        """y(x) + ε, ε ~ N(0, noise²) independently per point."""
        x = np.asarray(x, dtype=float)
        return self(x) + noise * rng.standard_normal(x.shape)


# y in [0.3, 2] over x in [0, 4] for all three, so every strong bias can fit every pair of points.
PROCESSES: dict[str, Process] = {
    "decay": Process(
        "decay", (2.0, 0.7, 0.0, 0.0, 0.0), "exp", "radioactive decay: N(t) = N0·exp(−t/τ), N0 = 2, 1/τ = 0.7"
    ),
    "line": Process("line", (0.0, 0.0, 0.0, -0.4, 2.0), "line", "uniform motion: position = 2 − 0.4·t"),
    "projectile": Process(
        "projectile", (0.0, 0.0, -0.5, 2.0, 0.0), "parabola", "a bullet fired from the origin: height = 2·x − 0.5·x²"
    ),
}


def similar_process(name: str, rng: np.random.Generator) -> Process:
    """A random member of the family of ``name`` (same law, other constants): the 'similar problems'.

    decay: N0 ∈ [1, 3], 1/τ ∈ [0.3, 1.2]; line: slope ∈ [−0.6, 0.6], offset ∈ [1, 3];
    projectile: speed ∈ [1.5, 2.5], ½g ∈ [0.3, 0.6].
    """
    if name == "decay":
        w = (rng.uniform(1, 3), rng.uniform(0.3, 1.2), 0.0, 0.0, 0.0)
    elif name == "line":
        w = (0.0, 0.0, 0.0, rng.uniform(-0.6, 0.6), rng.uniform(1, 3))
    elif name == "projectile":
        w = (0.0, 0.0, -rng.uniform(0.3, 0.6), rng.uniform(1.5, 2.5), 0.0)
    else:
        raise ValueError(f"unknown process {name!r}; choose one of {', '.join(PROCESSES)}")
    base = PROCESSES[name]
    return Process(name, tuple(float(v) for v in w), base.bias, base.description, base.x_range)


def bias_test_errors(
    x_train: np.ndarray,
    x_test: np.ndarray,
    noise: float = 0.0,
    seed: int = 0,
    n_repeats: int = 1,
) -> dict[str, dict[str, float]]:
    """Test MSE of each strong bias (columns) on data from each process (rows), averaged over repeats.

    For every process and repeat: sample the two training points (with noise), fit each bias with
    :func:`fit_two_points`, measure the MSE against the noise-free process on ``x_test``.
    Returns ``errors[process][bias]``.
    """
    rng = np.random.default_rng(seed)
    errors = {p: {b: 0.0 for b in BIASES} for p in PROCESSES}
    for name, process in PROCESSES.items():
        y_test = process(x_test)
        for _ in range(n_repeats):
            y_train = process.sample(x_train, noise, rng)
            for bias in BIASES:
                w = fit_two_points(x_train, y_train, bias)
                errors[name][bias] += mse(w, x_test, y_test) / n_repeats
    return errors


def fit_similar_problems(
    name: str,
    x: np.ndarray,
    n_problems: int = 20,
    noise: float = 0.02,
    lam: float = 0.01,
    seed: int = 0,
) -> np.ndarray:
    """Five-parameter L1 fits (every parameter penalised alike) of many problems of one family.

    The data scientist's experience: each problem is :func:`similar_process` sampled with noise on
    the points ``x`` (many, unlike the two of the task at hand), fitted by :func:`fit_l1` with a
    uniform mask. Feed the result to :func:`learn_mask`. Returns shape (n_problems, 5).
    """
    rng = np.random.default_rng(seed)
    x = np.asarray(x, dtype=float)
    weights = []
    for _ in range(n_problems):
        process = similar_process(name, rng)
        weights.append(fit_l1(x, process.sample(x, noise, rng), np.ones(5), lam=lam))
    return np.array(weights)


def opening_datasets(seed: int = 0, n_points: int = 25) -> dict[str, dict]:
    """The lecture's opening question: which data set looks more noisy, which is easier to fit?

    "A" looks like pure noise but is noise-free: y = sin(2π·9·x) sampled at random x — a rule,
    invisible to anyone expecting a smooth curve. "B" looks like a clean line but carries noise:
    y = 0.3 + 0.5·x + ε, ε ~ N(0, 0.05²). Whether data are 'noisy' or 'easy' depends on the model
    class we bring along: our inductive bias. Returns ``{name: {"x", "y", "rule", "truth"}}``
    with ``truth`` the noise-free generating function.
    """
    rng = np.random.default_rng(seed)
    x_a = np.sort(rng.uniform(0, 1, n_points))
    x_b = np.sort(rng.uniform(0, 1, n_points))

    def rule_a(x):
        return np.sin(2 * np.pi * 9 * np.asarray(x, dtype=float))

    def rule_b(x):
        return 0.3 + 0.5 * np.asarray(x, dtype=float)

    return {
        "A": {"x": x_a, "y": rule_a(x_a), "rule": "y = sin(2π·9·x), no noise", "truth": rule_a},
        "B": {
            "x": x_b,
            "y": rule_b(x_b) + 0.05 * rng.standard_normal(n_points),
            "rule": "y = 0.3 + 0.5·x + noise (σ = 0.05)",
            "truth": rule_b,
        },
    }
