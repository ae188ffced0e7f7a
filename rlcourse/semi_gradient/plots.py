"""Figures of lecture part 2 (semi-gradient vs full gradient). Each function returns a Figure."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from rlcourse.input_space.features import rbf_features
from rlcourse.semi_gradient.tabular_limit import TabularLimit

_FLOOR = 1e-18  # zeros drawn on a log axis


def plot_gradient_matrices(gradients: Mapping[str, np.ndarray], vmax: float | None = None) -> Figure:
    """Heat maps of gradient arrays (n_actions, J), one panel per entry, on a shared colour scale."""
    vmax = vmax or max(float(np.abs(g).max()) for g in gradients.values()) or 1.0
    fig = Figure(figsize=(3.2 * len(gradients), 2.6), layout="constrained")
    axes = fig.subplots(1, len(gradients), squeeze=False)[0]
    for ax, (title, grad) in zip(axes, gradients.items()):
        image = ax.imshow(grad, cmap="RdBu_r", vmin=-vmax, vmax=vmax, aspect="auto")
        ax.set(title=title, xlabel="feature j", ylabel="action row")
        ax.set_yticks(range(grad.shape[0]))
    fig.colorbar(image, ax=axes, label="∂E/∂w")
    return fig


def plot_chain_basis(n_states: int = 6, widths: Sequence[float] = (1.0, 0.4, 0.1)) -> Figure:
    """The chain's RBFs φ_j(s) = exp(−½((s − j)/σ)²) for a few widths: overlapping → sharp (one-hot)."""
    s = np.linspace(-0.5, n_states - 0.5, 600)[:, None]
    centers = np.arange(n_states, dtype=float)[:, None]
    fig = Figure(figsize=(3.6 * len(widths), 2.4), layout="constrained")
    axes = fig.subplots(1, len(widths), squeeze=False, sharey=True)[0]
    for ax, width in zip(axes, widths):
        ax.plot(s[:, 0], rbf_features(s, centers, np.array([width])), lw=1)
        ax.plot(centers[:, 0], np.ones(n_states), "k.", ms=4)
        ax.set(title=f"σ = {width:g}", xlabel="state s")
    axes[0].set_ylabel("φ_j(s)")
    return fig


def plot_tabular_limit(result: TabularLimit) -> Figure:
    """Gap to tabular SARSA versus RBF width (log-log; the width axis runs towards the tabular limit)."""
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.subplots()
    curves = [
        (result.semi, "semi-gradient, whole table", "C0", "-"),
        (result.full, "full gradient, whole table", "C3", "-"),
        (result.full_row_same, "full gradient, row a, when a = a'", "C3", "--"),
        (result.full_row_other, "full gradient, row a, when a ≠ a'", "C1", ":"),
    ]
    for values, label, color, style in curves:
        ax.loglog(result.widths, np.maximum(values, _FLOOR), style, color=color, label=label, marker=".")
    ax.axhline(result.full_limit, color="gray", lw=0.8, label="α γ max|δ| (full gradient's limit)")
    ax.axhline(1e-9, color="k", lw=0.6, ls="--", label="1e-9")
    ax.invert_xaxis()
    ax.set(
        xlabel="RBF width σ (in units of the state spacing)  →  sharper",
        ylabel="max |Q after FA step − Q after SARSA step|",
        title="Tabular limit: semi-gradient → SARSA, full gradient does not",
        ylim=(_FLOOR / 2, None),
    )
    ax.legend(fontsize=8, loc="lower left")
    return fig


def plot_value_trajectories(
    trajectories: Mapping[str, np.ndarray],
    fixed_points: Mapping[str, np.ndarray] | None = None,
    names: Sequence[str] = ("A", "B", "C"),
    xlabel: str = "episode",
) -> Figure:
    """Learned values per feature over time, one panel per method; dashed lines at the fixed points."""
    fig = Figure(figsize=(4.2 * len(trajectories), 3.4), layout="constrained")
    axes = fig.subplots(1, len(trajectories), squeeze=False, sharey=True)[0]
    for ax, (title, w) in zip(axes, trajectories.items()):
        for j, name in enumerate(names):
            ax.plot(w[:, j], color=f"C{j}", lw=1, label=f"v({name})")
            if fixed_points is not None and title in fixed_points:
                ax.axhline(fixed_points[title][j], color=f"C{j}", ls="--", lw=0.8)
        ax.set(title=title, xlabel=xlabel)
    axes[0].set_ylabel("value")
    axes[0].legend(fontsize=8)
    return fig


def plot_baird(trajectories: Mapping[str, np.ndarray], xlabel: str = "steps / sweeps") -> Figure:
    """Weights over time in Baird's counterexample, one panel per run (cf. Sutton & Barto Fig. 11.2)."""
    fig = Figure(figsize=(4.4 * len(trajectories), 3.6), layout="constrained")
    axes = fig.subplots(1, len(trajectories), squeeze=False)[0]
    for ax, (title, w) in zip(axes, trajectories.items()):
        ax.plot(w[:, :6], color="C0", lw=1)
        ax.plot([], color="C0", label="w1 … w6")
        ax.plot(w[:, 6], color="C2", label="w7")
        ax.plot(w[:, 7], color="C3", label="w8")
        ax.set(title=title, xlabel=xlabel)
    axes[0].set_ylabel("weight")
    axes[0].legend(fontsize=8)
    return fig
