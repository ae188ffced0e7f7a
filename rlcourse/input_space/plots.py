"""Figures of lecture part 1 (modelling the input space); every function returns a matplotlib Figure.

A "model" below is a pair ``(weights, features)``: weights w of shape (n_actions, J) and a feature map
``features(states (N, d)) -> (N, J)`` (e.g. :class:`rlcourse.input_space.features.FeatureMap`), so that
Q(s, a) = Σ_j w_aj φ_j(s). The state space is 2-D (Mountain Car: position x, velocity v).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Ellipse, Patch
from matplotlib.ticker import MaxNLocator

from rlcourse.input_space.features import FeatureMap

Model = tuple[np.ndarray, Callable[[np.ndarray], np.ndarray]]
ACTION_NAMES = ("push left", "no push", "push right")
ACTION_COLORS = ("tab:blue", "0.85", "tab:red")


def _grid(low: np.ndarray, high: np.ndarray, resolution: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mesh X, V (resolution, resolution) over the box and the states (resolution², 2), x along columns."""
    xs = np.linspace(low[0], high[0], resolution)
    vs = np.linspace(low[1], high[1], resolution)
    X, V = np.meshgrid(xs, vs)
    return X, V, np.stack([X.ravel(), V.ravel()], axis=1)


def _q_on_grid(model: Model, states: np.ndarray) -> np.ndarray:
    weights, features = model
    return features(states) @ np.asarray(weights).T  # (N, n_actions)


def _label_axes(ax, xlabel: str = "position x", ylabel: str = "velocity v") -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)


def plot_basis_functions(
    features: FeatureMap,
    low: np.ndarray,
    high: np.ndarray,
    *,
    highlight: tuple[int, ...] | None = None,
    resolution: int = 150,
) -> Figure:
    """Basis functions φ_j over the state space.

    Left: the 1σ ellipse of every φ_j around its centre s_j, with a few of them (``highlight``) drawn
    as a heat map. Right: a cut at the velocity row of centres nearest v = 0, φ_j(x, v) against x.
    """
    low, high = np.asarray(low, float), np.asarray(high, float)
    centers, widths = features.centers, features.widths
    if highlight is None:
        highlight = (0, len(centers) // 2 + int(np.sqrt(len(centers))) // 2, len(centers) - 1)
    X, V, states = _grid(low, high, resolution)
    phi = features(states)

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax, ax_cut = fig.subplots(1, 2)
    image = ax.pcolormesh(
        X,
        V,
        phi[:, list(highlight)].max(axis=1).reshape(X.shape),
        cmap="viridis",
        shading="auto",
        vmin=0,
        vmax=max(1.0, phi.max()),
    )
    fig.colorbar(image, ax=ax, label="φ_j(s)  (highlighted j)")
    for c, w in zip(centers, np.broadcast_to(widths, centers.shape)):  # widths (d,) or one row per centre
        ax.add_patch(Ellipse(c, 2 * w[0], 2 * w[1], fill=False, lw=0.6, color="w", alpha=0.7))
    ax.plot(centers[:, 0], centers[:, 1], "w.", ms=3)
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_title(f"{len(centers)} basis functions ({features.kind}), 1σ ellipses")
    _label_axes(ax)

    v0 = centers[np.argmin(np.abs(centers[:, 1])), 1]
    row = np.flatnonzero(np.isclose(centers[:, 1], v0))
    xs = np.linspace(low[0], high[0], 400)
    cut = features(np.stack([xs, np.full_like(xs, v0)], axis=1))
    ax_cut.plot(xs, cut[:, row], lw=1.2)
    ax_cut.plot(xs, cut[:, row].sum(axis=1), "k--", lw=1, label="Σ_j φ_j")
    ax_cut.set_title(f"cut at v = {v0:.3g}")
    ax_cut.set_xlabel("position x")
    ax_cut.set_ylabel("φ_j(x, v)")
    ax_cut.legend(loc="upper right")
    return fig


def plot_cost_to_go(
    models: Mapping[str, Model],
    low: np.ndarray,
    high: np.ndarray,
    *,
    resolution: int = 60,
    three_d: bool = True,
) -> Figure:
    """Cost-to-go −max_a Q(s, a) over the state space, one panel per model (e.g. 3×3 table vs RBF).

    For Mountain Car (reward −1 per step, γ = 1) it estimates the number of steps left to the goal.
    """
    low, high = np.asarray(low, float), np.asarray(high, float)
    X, V, states = _grid(low, high, resolution)
    fig = Figure(figsize=(5.6 * len(models), 4.6), layout="constrained")
    costs = {title: -_q_on_grid(model, states).max(axis=1).reshape(X.shape) for title, model in models.items()}
    # one scale for every panel: the models are compared by height, so the axes and colours must agree
    z_low, z_high = min(c.min() for c in costs.values()), max(c.max() for c in costs.values())
    for k, (title, cost) in enumerate(costs.items(), start=1):
        if three_d:
            ax = fig.add_subplot(1, len(models), k, projection="3d")
            ax.plot_surface(X, V, cost, cmap="viridis", vmin=z_low, vmax=z_high, linewidth=0, antialiased=True)
            ax.set_zlim(z_low, z_high)
            ax.view_init(elev=35, azim=-125)
            ax.zaxis.set_rotate_label(False)
            ax.set_zlabel("steps to go (−max_a Q)", rotation=90, labelpad=4)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                axis.set_major_locator(MaxNLocator(4))
            ax.tick_params(labelsize=8, pad=1)
        else:
            ax = fig.add_subplot(1, len(models), k)
            image = ax.pcolormesh(X, V, cost, cmap="viridis", vmin=z_low, vmax=z_high, shading="auto")
            fig.colorbar(image, ax=ax, label="−max_a Q")
        ax.set_title(title)
        _label_axes(ax)
    return fig


def plot_greedy_policy(
    models: Mapping[str, Model],
    low: np.ndarray,
    high: np.ndarray,
    *,
    resolution: int = 150,
    action_names: tuple[str, ...] = ACTION_NAMES,
) -> Figure:
    """Greedy action argmax_a Q(s, a) over the state space, one panel per model."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    X, V, states = _grid(low, high, resolution)
    n_actions = len(action_names)
    cmap = ListedColormap(ACTION_COLORS[:n_actions] if n_actions <= 3 else None)
    fig = Figure(figsize=(4.8 * len(models), 4.2), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(models)))
    for ax, (title, model) in zip(axes, models.items()):
        greedy = _q_on_grid(model, states).argmax(axis=1).reshape(X.shape)
        ax.pcolormesh(X, V, greedy, cmap=cmap, vmin=-0.5, vmax=n_actions - 0.5, shading="auto")
        ax.set_title(title)
        _label_axes(ax)
    fig.legend(
        handles=[Patch(color=cmap(i), label=name) for i, name in enumerate(action_names)],
        loc="outside lower center",
        ncols=n_actions,
    )
    return fig


def plot_learning_curves(
    curves: Mapping[str, np.ndarray],
    *,
    band: str = "quantile",
    log: bool = True,
    reference: tuple[float, str] | None = None,
) -> Figure:
    """Steps per episode, mean over runs with a band: ``band="std"`` (mean ± std) or ``"quantile"`` (10–90 %).

    ``curves`` maps a label to steps of shape (n_runs, episodes); ``reference`` draws a horizontal line
    (value, label), e.g. a published figure.
    """
    fig = Figure(figsize=(7, 4.2), layout="constrained")
    ax = fig.subplots()
    for label, steps in curves.items():
        steps = np.atleast_2d(np.asarray(steps, float))
        episodes = np.arange(1, steps.shape[1] + 1)
        mean = steps.mean(axis=0)
        if band == "std":
            lo, hi = mean - steps.std(axis=0), mean + steps.std(axis=0)
        else:
            lo, hi = np.quantile(steps, [0.1, 0.9], axis=0)
        (line,) = ax.plot(episodes, mean, lw=1.5, label=f"{label} ({steps.shape[0]} runs)")
        ax.fill_between(episodes, np.maximum(lo, 1), hi, color=line.get_color(), alpha=0.2, lw=0)
    if reference is not None:
        ax.axhline(reference[0], color="k", ls=":", lw=1, label=reference[1])
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel("steps per episode")
    ax.set_title(f"mean over runs, band: {'mean ± std' if band == 'std' else '10–90 % quantiles'}")
    ax.legend()
    return fig
