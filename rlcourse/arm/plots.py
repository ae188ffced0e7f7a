"""Figures of the arm experiments (each returns a matplotlib Figure; nothing is shown)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from rlcourse.arm.model import BASE, Condition, joint_positions


def plot_reaches(paths: dict[str, np.ndarray], conditions: list[Condition], title: str = "") -> Figure:
    """End-effector paths per policy kind: ``paths[kind]`` holds states (n_conditions, T, 6) from the conditions;
    the arm is drawn in its start pose, targets are stars."""
    fig, axes = plt.subplots(1, len(paths), figsize=(4 * len(paths), 4), squeeze=False, sharey=True)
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
    fig, ax = plt.subplots(figsize=(5, 3.5))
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
