"""Figures of lecture part 6's example 1, the 16-state board; each returns a Figure."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.patches import RegularPolygon

from rlcourse.inductive_bias import sixteen_states as ss


def plot_board(task: str = "climb", values: np.ndarray | None = None) -> Figure:
    """The 16-state hexagonal board of example 1: cells, walls, goal edge and start cells.

    ``values`` (16,) colours the cells (e.g. max_a Q(s, a)); by default the cells show z.
    """
    next_state = ss.transition_table(task)
    starts = ss.start_states(task)
    values = ss.state_z(np.arange(ss.N_STATES)) if values is None else np.asarray(values)
    fig = Figure(figsize=(5, 4.3), layout="constrained")
    ax = fig.subplots()
    low, high = float(np.min(values)), float(np.max(values))
    colors = colormaps["Blues"]
    for s in range(ss.N_STATES):
        row, col = divmod(s, ss.N_COLS)
        cx, cy = col + 0.5 * (row % 2), row * np.sqrt(3) / 2
        shade = 0.15 + 0.6 * (values[s] - low) / (high - low if high > low else 1.0)
        ax.add_patch(
            RegularPolygon(
                (cx, cy),
                6,
                radius=0.57,
                facecolor=colors(shade),
                edgecolor="tab:orange" if s in starts else "w",
                lw=3 if s in starts else 1,
            )
        )
        ax.text(cx, cy, str(s), ha="center", va="center", fontsize=10)
        for direction in ss.DIRECTIONS:  # a wall: the shared edge of two neighbours that do not connect
            t = ss.neighbour(row, col, direction, "climb")
            if t is not None and t != ss.GOAL and next_state[s, ss.DIRECTIONS.index(direction)] < 0:
                tx, ty = t % ss.N_COLS + 0.5 * ((t // ss.N_COLS) % 2), (t // ss.N_COLS) * np.sqrt(3) / 2
                mx, my, nx, ny = (cx + tx) / 2, (cy + ty) / 2, -(ty - cy), tx - cx
                half = 0.5 / np.sqrt(3) / np.hypot(nx, ny)  # half the edge length, R/2
                ax.plot([mx - half * nx, mx + half * nx], [my - half * ny, my + half * ny], color="k", lw=4)
        if row == ss.N_ROWS - 1 and next_state[s].max() == ss.GOAL:  # the goal edge above
            ax.plot([cx - 0.5, cx + 0.5], [cy + 0.6, cy + 0.6], color="tab:green", lw=6)
    top = (ss.N_ROWS - 1) * np.sqrt(3) / 2 + 0.9
    ax.text(ss.N_COLS / 2, top, "goal", ha="center", color="tab:green", fontsize=11)
    ax.set_xlim(-0.8, ss.N_COLS + 0.3)
    ax.set_ylim(-0.8, top + 0.4)
    ax.set_aspect("equal")
    ax.set_yticks(
        [r * np.sqrt(3) / 2 for r in range(ss.N_ROWS)],
        [f"z = {ss.state_z(ss.N_COLS * r):+.2f}" for r in range(ss.N_ROWS)],
    )
    ax.set_xticks([])
    ax.set_title(f'task "{task}" (orange: start cells, black: wall)')
    return fig


def plot_example1_curves(results: Mapping[str, Mapping[str, Mapping[str, np.ndarray]]]) -> Figure:
    """Steps per episode (mean ± s.e.m. over seeds) of each coding, one panel per task."""
    fig = Figure(figsize=(5 * len(results), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(results), sharey=True))
    for ax, (task, by_coding) in zip(axes, results.items()):
        shortest = ss.distance_to_goal(task)[list(ss.start_states(task))].mean()
        for coding, r in by_coding.items():
            steps = np.asarray(r["steps"], dtype=float)
            mean, sem = steps.mean(axis=0), steps.std(axis=0) / np.sqrt(len(steps))
            episodes = np.arange(1, steps.shape[1] + 1)
            label = f"{coding} (learned after {np.mean(r['episodes_to_learn']):.1f} episodes)"
            (line,) = ax.plot(episodes, mean, lw=2, label=label)
            ax.fill_between(episodes, mean - sem, mean + sem, color=line.get_color(), alpha=0.2)
        ax.axhline(shortest, color="k", ls=":", lw=1, label="shortest path")
        ax.set_title(f'task "{task}"')
        ax.set_xlabel("episode")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("steps to the goal")
    return fig
