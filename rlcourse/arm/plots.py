"""Figures of the arm experiments (each returns a matplotlib Figure, not registered with pyplot: nothing is shown
twice in a notebook, nothing stays open)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from rlcourse.arm.model import BASE, Condition, joint_positions


def plot_reaches(paths: dict[str, np.ndarray], conditions: list[Condition], title: str = "") -> Figure:
    """End-effector paths per policy kind: ``paths[kind]`` holds states (n_conditions, T, 6) from the conditions;
    the arm is drawn in its start pose, targets are stars."""
    fig = Figure(figsize=(4 * len(paths), 4))
    axes = fig.subplots(1, len(paths), squeeze=False, sharey=True)
    for ax, (kind, X) in zip(axes[0], paths.items()):
        for i, c in enumerate(conditions):
            colour = f"C{i}"
            elbow, tip = joint_positions(np.asarray(c.angles))
            ax.plot(*np.array([BASE, elbow, tip]).T, color=colour, alpha=0.3, lw=3)
            ax.plot(X[i, :, 4], X[i, :, 5], color=colour, lw=1)
            ax.plot(*X[i, -1, 4:6], "o", color=colour, ms=4)
            ax.plot(*c.target, "*", color="tab:blue", ms=14, mec="k")
        ax.plot(*BASE, "s", color="tab:green", ms=8)
        ax.set_title(kind)
        ax.set_aspect("equal")
        ax.set_xlabel("x")
    axes[0, 0].set_ylabel("y")
    fig.suptitle(title or "end-effector paths (thin) from the start poses (thick) to the targets (stars)")
    fig.tight_layout()
    return fig


def plot_gps_costs(costs: dict[str, list[float]], trajectory_costs: dict[str, list[float]] | None = None) -> Figure:
    """Policy cost on the train conditions per GPS iteration, per policy kind (dashed: the trajectories' samples)."""
    fig = Figure(figsize=(5, 3.5))
    ax = fig.subplots()
    for i, (kind, values) in enumerate(costs.items()):
        ax.plot(np.arange(1, len(values) + 1), values, "o-", color=f"C{i}", label=f"{kind} policy")
        if trajectory_costs and kind in trajectory_costs:
            t = trajectory_costs[kind]
            ax.plot(np.arange(1, len(t) + 1), t, "--", color=f"C{i}", alpha=0.6)
    ax.set_xlabel("GPS iteration")
    ax.set_ylabel("cost Σ_t ℓ_t, mean over train conditions")
    ax.set_yscale("log")
    ax.legend()
    fig.tight_layout()
    return fig


def _draw_condition(ax, condition: Condition, colour: str = "C0") -> None:
    """The arm in a condition's start pose (thick, pale), the base (green square) and the target (blue star)."""
    elbow, tip = joint_positions(np.asarray(condition.angles))
    ax.plot(*np.array([BASE, elbow, tip]).T, color=colour, alpha=0.3, lw=3)
    ax.plot(*condition.target, "*", color="tab:blue", ms=14, mec="k")
    ax.plot(*BASE, "s", color="tab:green", ms=8)


def plot_ilqr(costs: list[float], samples: np.ndarray, condition: Condition) -> Figure:
    """iLQR on one condition: the best mean sampled cost after each iteration (left, log scale) and the sampled
    end-effector paths (n, T, 6) of the final controller (right)."""
    fig = Figure(figsize=(9, 3.8))
    left, right = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.2, 1]})
    left.semilogy(np.arange(1, len(costs) + 1), costs, "o-")
    left.set_xlabel("iLQR iteration")
    left.set_ylabel("mean cost Σ_t ℓ_t of the samples")
    left.set_title("trajectory optimisation on fitted dynamics")
    _draw_condition(right, condition)
    for i, X in enumerate(samples):
        right.plot(X[:, 4], X[:, 5], color="C1", lw=1, label="sampled runs" if i == 0 else None)
        right.plot(*X[-1, 4:6], "o", color="C1", ms=4)
    right.set_aspect("equal", adjustable="datalim")  # a flat start pose must not squash the panel
    right.set_xlabel("x")
    right.set_ylabel("y")
    right.set_title("end-effector paths of the final controller")
    right.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


def _to_pixels(points: np.ndarray, size: int) -> np.ndarray:
    """Feature coordinates in [−1, 1] (x right, y down) → pixel coordinates (column, row) of an image of ``size``."""
    return (np.asarray(points) + 1.0) / 2.0 * (size - 1)


def plot_feature_points(images: np.ndarray, points: np.ndarray, titles: list[str] | None = None) -> Figure:
    """Camera images (n, H, W, 3) with the vision network's feature points (n, C, 2), in [−1, 1], drawn over
    them: one numbered marker per feature map, the same colour for the same map in every image."""
    images = np.asarray(images)
    n = len(images)
    fig = Figure(figsize=(3.2 * n, 3.5))
    axes = fig.subplots(1, n, squeeze=False)
    for i, ax in enumerate(axes[0]):
        size = images[i].shape[0]
        ax.imshow(images[i])
        for c, (col, row) in enumerate(_to_pixels(points[i], size)):
            ax.plot(col, row, "o", ms=9, mfc="none", mec=f"C{c % 10}", mew=2)
            ax.annotate(str(c), (col, row), xytext=(4, 4), textcoords="offset points", color=f"C{c % 10}",
                        fontsize=8, weight="bold")  # fmt: skip
        ax.set_xticks([])
        ax.set_yticks([])
        if titles:
            ax.set_title(titles[i], fontsize=9)
    fig.suptitle("feature points: the expected position of each map's spatial softmax (circles, numbered by map)")
    fig.tight_layout()
    return fig


def plot_final_distances(distances: dict[str, dict[str, np.ndarray]], reference: str = "") -> Figure:
    """Final end-effector distance per condition and policy kind, ``distances[kind][split]`` (n,), one panel per
    split, the mean of each kind as a dashed line (the thesis's Figs. 5.3 and 5.4)."""
    splits = list(next(iter(distances.values())))
    fig = Figure(figsize=(5 * len(splits), 3.6))
    axes = fig.subplots(1, len(splits), squeeze=False, sharey=True)
    width = 0.8 / len(distances)
    for ax, split in zip(axes[0], splits):
        for j, (kind, per_split) in enumerate(distances.items()):
            d = np.asarray(per_split[split])
            ax.bar(np.arange(len(d)) + (j - (len(distances) - 1) / 2) * width, d, width, color=f"C{j}",
                   label=f"{kind} (mean {d.mean():.2f})")  # fmt: skip
            ax.axhline(d.mean(), color=f"C{j}", ls="--", lw=1)
        ax.set_xticks(np.arange(len(d)))
        ax.set_xlabel(f"{split} condition")
        ax.set_title(f"{split} conditions")
        ax.legend(fontsize=8)
    axes[0, 0].set_ylabel("final distance to the target")
    fig.suptitle(reference or "final end-effector distance to the target (lower is better)")
    fig.tight_layout()
    return fig


def plot_target_estimates(states: np.ndarray, estimates: np.ndarray, conditions: list[Condition]) -> Figure:
    """Along each run of the img policy: the error of the vision network's target estimate |ĝ_t − g| (left) and the
    end-effector distance |e_t − g| (right), per condition; states (n, T, 6), estimates (n, T, 2)."""
    targets = np.array([c.target for c in conditions])
    fig = Figure(figsize=(9, 3.4))
    left, right = fig.subplots(1, 2, sharex=True)
    for i in range(len(conditions)):
        left.plot(np.linalg.norm(estimates[i] - targets[i], axis=1), color=f"C{i}", label=f"condition {i}")
        right.plot(np.linalg.norm(states[i, :, 4:6] - targets[i], axis=1), color=f"C{i}")
    left.set_title("error of the target estimate the policy sees")
    right.set_title("end-effector distance to the target")
    for ax in (left, right):
        ax.set_xlabel("time step")
    left.set_ylabel("distance (world units)")
    left.legend(fontsize=8)
    fig.tight_layout()
    return fig
