"""Figures of the apprenticeship-learning part; each returns a matplotlib Figure and runs in seconds."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from rlcourse.apprenticeship.irl import ApprenticeshipResult
from rlcourse.apprenticeship.terrain import COLORS, TERRAINS, check_terrain, terrain_features


def plot_terrain_paths(terrain: np.ndarray, paths: Mapping[str, list[int]]) -> Figure:
    """The map in the thesis's colours (Fig. 2.1) with greedy paths drawn over it (Figs. 2.4, 2.5)."""
    terrain = check_terrain(terrain)
    fig = Figure(figsize=(7, 5), layout="constrained")
    ax = fig.subplots()
    ax.imshow(COLORS[terrain])
    for (name, cells), color in zip(paths.items(), ["white", "yellow", "cyan"]):
        rows, cols = np.divmod(np.asarray(cells), len(terrain))
        ax.plot(cols, rows, "-o", color=color, ms=3, lw=2, label=f"{name} ({len(cells)} cells)")
    handles = [ax.plot([], [], "s", color=COLORS[k] / 255, label=t)[0] for k, t in enumerate(TERRAINS)]
    ax.legend(
        handles=[*ax.get_legend_handles_labels()[0][: len(paths)], *handles],
        fontsize=8,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        facecolor="0.8",  # grey: the white path would vanish on a white legend
    )  # beside the map: over it, it hides the paths
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"{len(terrain)}×{len(terrain)} terrain: start top left, goal bottom right")
    return fig


def plot_reward_maps(terrain: np.ndarray, weights: Mapping[str, np.ndarray]) -> Figure:
    """Reward maps r(s) = w·φ(s) of each weight vector (true and recovered), standardised to mean 0, sd 1 (IRL
    recovers a reward only up to scale and, for MaxEnt's fixed-length paths, an added constant)."""
    phi = terrain_features(terrain)
    size = len(terrain)
    fig = Figure(figsize=(3.2 * len(weights), 3.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(weights)))
    for ax, (name, w) in zip(axes, weights.items()):
        r = phi @ np.asarray(w, dtype=float)
        image = ax.imshow(((r - r.mean()) / (r.std() or 1.0)).reshape(size, size), cmap="RdYlGn")
        ax.set_title(name, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(image, ax=axes.tolist(), label="standardised reward")
    return fig


def plot_margins(results: Mapping[str, ApprenticeshipResult]) -> Figure:
    """Feature-expectation distance t^(i) = ||μ_E − μ̄^(i−1)|| per iteration, one line per method (log scale)."""
    fig = Figure(figsize=(6, 3.5), layout="constrained")
    ax = fig.subplots()
    for name, result in results.items():
        ax.semilogy(np.arange(1, len(result.margins) + 1), np.maximum(result.margins, 1e-16), "-o", ms=3, label=name)
    ax.set_xlabel("iteration i")
    ax.set_ylabel("t(i) = ||μ_E − μ̄||₂")
    ax.set_title("apprenticeship learning: distance to the expert's feature expectations")
    ax.legend(fontsize=8)
    return fig


def plot_values(results: Mapping[str, ApprenticeshipResult], true_weights: np.ndarray, expert_value: float) -> Figure:
    """Each iterate's value w*·μ^(j) under the expert's (unknown to the learner) reward, the selected mixture's
    value, and the expert's value."""
    fig = Figure(figsize=(6, 3.5), layout="constrained")
    ax = fig.subplots()
    for (name, result), color in zip(results.items(), ["tab:blue", "tab:orange", "tab:green"]):
        values = result.mus @ true_weights
        ax.plot(values / expert_value, "-o", ms=3, color=color, label=f"{name}: π(j)")
        ax.axhline(
            result.mixture @ values / expert_value, color=color, ls="--", lw=1, label=f"{name}: selected mixture"
        )
    ax.axhline(1.0, color="k", lw=1, label="expert")
    ax.set_ylim(max(ax.get_ylim()[0], -1.0), 1.05)
    ax.set_xlabel("iteration j")
    ax.set_ylabel("value / expert's value")
    ax.set_title("learner's value under the expert's reward")
    ax.legend(fontsize=7)
    return fig


def plot_visitation(terrain: np.ndarray, demos: np.ndarray, visits: np.ndarray, gradient_norms: list[float]) -> Figure:
    """MaxEnt IRL's fit: the expert's state visit counts per path (1/m) Σ_i Σ_t [s_t^(i) = s] (left), the expected
    ones Σ_t D_t(s) under the recovered reward (middle; ``visits`` (T, S) from the forward pass) on one colour scale,
    and the gradient norm ||f̃ − Σ_t D_t φ|| per ascent step (right, log scale). The goal, where both sit once they
    arrive, is left out of the colour scale (drawn white), so that the routes to it show."""
    terrain = check_terrain(terrain)
    size = len(terrain)
    expert = np.bincount(np.asarray(demos).ravel(), minlength=terrain.size) / len(demos)
    expected = np.asarray(visits).sum(axis=0)
    fig = Figure(figsize=(11.5, 3.6), layout="constrained")
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 1.3]})
    top = max(expert[:-1].max(), expected[:-1].max())
    cmap = matplotlib.colormaps["magma"].with_extremes(bad="white")
    for ax, counts, title in ((axes[0], expert, "expert: visits per path"),
                              (axes[1], expected, "MaxEnt: expected visits Σ_t D_t")):  # fmt: skip
        shown = np.ma.masked_array(counts, mask=np.arange(terrain.size) == terrain.size - 1)
        image = ax.imshow(shown.reshape(size, size), cmap=cmap, vmin=0, vmax=top)
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(image, ax=axes[:2].tolist(), label="visits per path (goal: white)", shrink=0.9)
    axes[2].semilogy(np.arange(1, len(gradient_norms) + 1), gradient_norms)
    axes[2].set_xlabel("gradient-ascent step")
    axes[2].yaxis.tick_right()
    axes[2].set_title("||∇L(θ)|| = ||expert − expected feature counts||", fontsize=9)
    return fig
