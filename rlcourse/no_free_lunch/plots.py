"""Figures of lecture part 5 (no free lunch, inductive bias); each returns a Figure."""

from __future__ import annotations

from collections.abc import Mapping
from fractions import Fraction

import numpy as np
from matplotlib.figure import Figure

from rlcourse.no_free_lunch.two_point import PROCESSES, Process, predict

BIAS_LABELS = {
    "exp": "exponential decay (w3=w4=w5=0)",
    "line": "straight line (w1=w2=w3=0)",
    "parabola": "parabola through 0 (w1=w2=w5=0)",
}
BIAS_COLORS = {"exp": "tab:green", "line": "tab:blue", "parabola": "tab:red", "weak": "tab:gray"}


def plot_opening_datasets(datasets: Mapping[str, dict], reveal: bool = False) -> Figure:
    """The two data sets of the opening question side by side; ``reveal`` draws their generating rules."""
    fig = Figure(figsize=(9, 3.4), layout="constrained")
    axes = fig.subplots(1, len(datasets), sharey=True)
    for ax, (name, data) in zip(np.atleast_1d(axes), datasets.items()):
        ax.plot(data["x"], data["y"], "o", color="k", ms=4)
        if reveal:
            grid = np.linspace(0, 1, 600)
            ax.plot(grid, data["truth"](grid), color="tab:orange", lw=1.2)
            ax.set_title(f"data set {name}: {data['rule']}", fontsize=9)
        else:
            ax.set_title(f"data set {name}")
        ax.set_xlabel("x")
    np.atleast_1d(axes)[0].set_ylabel("y")
    return fig


def plot_two_point_fits(
    x_train: np.ndarray,
    y_train: np.ndarray,
    fits: Mapping[str, np.ndarray],
    process: Process | None = None,
    x_range: tuple[float, float] = (0.0, 4.0),
    title: str = "",
    ylim: tuple[float, float] | None = (-1.0, 3.0),
) -> Figure:
    """Fitted curves through the two training points, with the noise-free process as test data.

    ``fits`` maps a bias name ("exp", "line", "parabola", or any label) to w of shape (5,).
    """
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    grid = np.linspace(*x_range, 300)
    if process is not None:
        x_test = np.linspace(*x_range, 17)
        ax.plot(x_test, process(x_test), "s", color="0.6", ms=5, label=f"test data ({process.name})")
    for name, w in fits.items():
        ax.plot(grid, predict(w, grid), color=BIAS_COLORS.get(name), lw=2, label=BIAS_LABELS.get(name, name))
    ax.plot(x_train, y_train, "o", color="k", ms=8, zorder=5, label="the two training points")
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title or "y = w1·exp(−w2·x) + w3·x² + w4·x + w5")
    ax.legend(fontsize=8)
    return fig


def plot_bias_errors(errors: Mapping[str, Mapping[str, float]]) -> Figure:
    """Test MSE of each strong bias (columns) on data of each origin (rows), log colour scale."""
    processes, biases = list(errors), list(next(iter(errors.values())))
    table = np.array([[errors[p][b] for b in biases] for p in processes])
    fig = Figure(figsize=(6, 3.5), layout="constrained")
    ax = fig.subplots()
    image = ax.imshow(np.log10(table + 1e-6), cmap="viridis_r")
    for i in range(len(processes)):
        for j in range(len(biases)):
            ax.text(
                j,
                i,
                f"{table[i, j]:.2g}",
                ha="center",
                va="center",
                color="w" if table[i, j] > np.median(table) else "k",
            )
    ax.set_xticks(range(len(biases)), [b for b in biases])
    ax.set_yticks(
        range(len(processes)), [f"{p}\n(matches {PROCESSES[p].bias})" if p in PROCESSES else p for p in processes]
    )
    ax.set_xlabel("inductive bias of the fit")
    ax.set_ylabel("origin of the data")
    ax.set_title("test error (MSE) after fitting two points")
    fig.colorbar(image, ax=ax, label="log10 MSE")
    return fig


def plot_augmentation(
    x_train: np.ndarray,
    y_train: np.ndarray,
    augmented: Mapping[str, tuple[np.ndarray, np.ndarray]],
    fits: Mapping[str, np.ndarray],
    process: Process | None = None,
    x_range: tuple[float, float] = (0.0, 4.0),
    ylim: tuple[float, float] | None = (-1.0, 3.0),
) -> Figure:
    """Augmented data (one marker style per kind) and the five-parameter fits they allow."""
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    grid = np.linspace(*x_range, 300)
    if process is not None:
        ax.plot(grid, process(grid), "--", color="0.6", label=f"true curve ({process.name})")
    markers = iter(["x", "^", "v", "+"])
    colors = iter(["tab:purple", "tab:orange", "tab:brown", "tab:cyan"])
    for name, (xa, ya) in augmented.items():
        ax.plot(xa, ya, next(markers), color=next(colors), ms=7, label=name)
    line_colors = iter(["tab:purple", "tab:orange", "tab:gray", "tab:green"])
    for name, w in fits.items():
        ax.plot(grid, predict(w, grid), color=next(line_colors), lw=2, label=f"fit: {name}")
    ax.plot(x_train, y_train, "o", color="k", ms=8, zorder=5, label="the two training points")
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("data augmentation: all five parameters from two points")
    ax.legend(fontsize=7)
    return fig


def plot_nfl_table(table: Mapping[str, Mapping[str, Fraction]], n_bits: int | None = None) -> Figure:
    """Mean off-training-set accuracy of each learner (bars) on each set of functions (groups)."""
    learners = list(table)
    subsets = list(next(iter(table.values())))
    fig = Figure(figsize=(9, 3.8), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / len(learners)
    for i, learner in enumerate(learners):
        values = [float(table[learner][s]) for s in subsets]
        ax.bar(np.arange(len(subsets)) + (i - (len(learners) - 1) / 2) * width, values, width, label=learner)
    ax.axhline(0.5, color="k", lw=1, ls="--")
    ax.set_xticks(range(len(subsets)), subsets)
    ax.set_ylim(0, 1)
    ax.set_ylabel("mean off-training-set accuracy")
    ax.set_title(
        "no free lunch: every learner averages exactly ½ over all functions"
        + (f" (n = {n_bits} bits)" if n_bits else "")
    )
    ax.legend(fontsize=8, ncols=len(learners), loc="upper center", bbox_to_anchor=(0.5, -0.12))
    return fig


def plot_accuracy_distribution(correct: Mapping[str, np.ndarray], n_test: int) -> Figure:
    """Histogram over all functions of the off-training-set accuracy, one panel per learner."""
    fig = Figure(figsize=(3 * len(correct), 2.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(correct), sharey=True))
    for ax, (name, counts) in zip(axes, correct.items()):
        histogram = np.bincount(np.asarray(counts), minlength=n_test + 1) / len(counts)
        ax.bar(np.arange(n_test + 1) / n_test, histogram, width=0.8 / n_test, color="tab:blue")
        ax.axvline(np.mean(counts) / n_test, color="k", ls="--", lw=1)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("accuracy off the training set")
    axes[0].set_ylabel("fraction of all functions")
    return fig
