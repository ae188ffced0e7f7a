"""Figures of lecture example 2 (the place-cell robot); each function returns a matplotlib Figure."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from rlcourse.navigation.arena import Arena, Layout, action_direction, load_layout
from rlcourse.navigation.experiment import NavigationResult


def _draw_layout(ax, layout: Layout) -> None:
    ax.add_patch(Circle(layout.goal_center, layout.goal_radius, color="tab:green", alpha=0.35, lw=0))
    for polygon in layout.obstacles:
        ax.add_patch(Polygon(polygon, closed=True, color="0.5"))
    colours = [str(np.clip(g, 0, 0.9)) for g in layout.grey]
    ax.add_collection(LineCollection(layout.segments, colors=colours, linewidths=4))
    for (a, b), period in zip(layout.segments, layout.stripe_period):
        if np.isfinite(period):  # mark striped walls
            ax.add_collection(LineCollection([[a, b]], colors="k", linewidths=4, linestyles=(0, (1, 1))))
    width, height = layout.size
    ax.set_xlim(-2, width + 2), ax.set_ylim(-2, height + 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)"), ax.set_ylabel("y (cm)")


def plot_arena(
    layout: Layout, trajectories: Sequence[np.ndarray] = (), title: str = "", first_trial: int = 1
) -> Figure:
    """The arena (walls in their grey levels, striped walls dotted, goal green) with trajectories.

    ``first_trial`` numbers the legend (trajectories are trials first_trial, first_trial + 1, …).
    """
    fig = Figure(figsize=(5.5, 4.3), layout="constrained")
    ax = fig.subplots()
    _draw_layout(ax, layout)
    for k, path in enumerate(trajectories):
        ax.plot(
            path[:, 0],
            path[:, 1],
            "-",
            lw=1,
            alpha=0.8,
            label=f"trial {first_trial + k}" if len(trajectories) < 6 else None,
        )
        ax.plot(*path[0], "o", color="k", ms=3)
    if 0 < len(trajectories) < 6:
        ax.legend(fontsize=7, loc="lower left")
    ax.set_title(title or layout.name)
    return fig


def plot_view(image: np.ndarray, responses: np.ndarray | None = None, fov_deg: float = 360.0) -> Figure:
    """The panoramic camera image, and below it the Gabor amplitudes (azimuth × kernel)."""
    rows = 2 if responses is not None else 1
    fig = Figure(figsize=(9, 1.6 * rows + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, 1))
    axes[0].imshow(image, cmap="gray", vmin=0, vmax=1, aspect="auto", extent=(fov_deg / 2, -fov_deg / 2, -0.5, 0.5))
    axes[0].set_yticks([]), axes[0].set_xlabel("azimuth relative to gaze (°)")
    axes[0].set_title("panoramic view")
    if responses is not None:
        axes[1].imshow(responses.T, aspect="auto", cmap="magma", origin="lower")
        axes[1].set_xlabel("sample location (azimuth)"), axes[1].set_ylabel("kernel")
        axes[1].set_title(f"Gabor amplitudes ({responses.size} responses)")
    return fig


def plot_view_cells(result: NavigationResult, cells: Sequence[int] = ()) -> Figure:
    """Where the view cells were recruited, and the activity field of a few of them over the arena."""
    from rlcourse.navigation.env import PlaceCellArenaEnv
    from rlcourse.navigation.experiment import make_env
    from rlcourse.navigation.view_cells import normalize

    env: PlaceCellArenaEnv = make_env(result.config, result.functions)
    cells = list(cells) or list(np.linspace(0, result.n_cells - 1, 3).astype(int))
    width, height = env.arena.layout.size
    xs, ys = np.arange(4, width, 4.0), np.arange(4, height, 4.0)
    fields = np.full((len(cells), len(ys), len(xs)), np.nan)
    for i, y in enumerate(ys):
        for k, x in enumerate(xs):
            if env.arena.is_free(np.array([[x, y]]))[0]:
                env.arena.place(np.array([x, y]), heading=0.0)
                phi = result.view_cells.activities(normalize(env._observe()))
                fields[:, i, k] = phi[cells]
    fig = Figure(figsize=(4 * (len(cells) + 1), 3.4), layout="constrained")
    axes = fig.subplots(1, len(cells) + 1)
    _draw_layout(axes[0], env.arena.layout)
    stored = np.array([p for p in result.view_cells.positions if p is not None])
    axes[0].plot(stored[:, 0], stored[:, 1], ".", ms=3, color="tab:blue")
    axes[0].set_title(f"{result.n_cells} view cells recruited")
    for ax, j, field in zip(axes[1:], cells, fields):
        mesh = ax.pcolormesh(xs, ys, field, vmin=0, vmax=1, cmap="viridis", shading="nearest")
        ax.plot(*result.view_cells.positions[j], "r+", ms=10)
        ax.set_aspect("equal"), ax.set_title(f"cell {j}: φ over the arena")
    fig.colorbar(mesh, ax=axes[-1], shrink=0.8)
    return fig


def plot_needle_map(result: NavigationResult, spacing: float = 5.0) -> Figure:
    """The learned direction argmax_a Q(s, a) at grid points: the navigation map after the trials."""
    from rlcourse.navigation.experiment import greedy_direction_map

    points, actions = greedy_direction_map(result, spacing)
    arrows = action_direction(actions)
    fig = Figure(figsize=(5.5, 4.3), layout="constrained")
    ax = fig.subplots()
    _draw_layout(ax, load_layout(result.config.layout))
    ax.quiver(
        points[:, 0],
        points[:, 1],
        arrows[:, 0],
        arrows[:, 1],
        angles="xy",
        scale_units="xy",
        scale=1 / (0.8 * spacing),
        width=0.004,
    )
    ax.set_title(f"greedy direction after {len(result.latencies)} trials")
    return fig


def plot_latency(results: Mapping[str, Sequence[NavigationResult]], relative: bool = False) -> Figure:
    """Escape latency over trials: median over seeds with the inter-quartile band, per condition.

    ``relative``: latency / shortest path of each trial's start (removes the luck of near or far starts).
    """
    fig = Figure(figsize=(6, 3.8), layout="constrained")
    ax = fig.subplots()
    for label, runs in results.items():
        latency = np.array([r.latencies for r in runs], dtype=float)
        if relative:
            latency /= np.maximum(np.array([r.shortest for r in runs], dtype=float), 1)
        trials = np.arange(1, latency.shape[1] + 1)
        low, median, high = np.percentile(latency, [25, 50, 75], axis=0)
        ax.plot(trials, median, "-o", ms=3, label=f"{label} ({len(runs)} seeds)")
        ax.fill_between(trials, low, high, alpha=0.2)
    if relative:
        ax.axhline(1.5, color="k", ls=":", lw=1, label="1.5 × shortest path")
    else:
        shortest = np.median([r.shortest for runs in results.values() for r in runs])
        ax.axhline(shortest, color="k", ls=":", lw=1, label="shortest path (median start)")
    ax.set_yscale("log")
    ax.set_xlabel("trial"), ax.set_ylabel("escape latency / shortest path" if relative else "escape latency (steps)")
    ax.legend(fontsize=8)
    return fig


def plot_top_view(arena: Arena) -> Figure:
    """The environment's rgb_array frame as a figure (what ``env.render()`` returns)."""
    from rlcourse.navigation.env import render_arena

    fig = Figure(figsize=(5, 3.9), layout="constrained")
    ax = fig.subplots()
    ax.imshow(render_arena(arena))
    ax.set_axis_off()
    return fig


def plot_latency_ratios(ratios: Mapping[str, Sequence[float]], goal: float | None = 1.5) -> Figure:
    """Escape latency / shortest path per seed (dots) and their median (bar), one column per condition or layout."""
    fig = Figure(figsize=(1.3 * len(ratios) + 2, 3.4), layout="constrained")
    ax = fig.subplots()
    for k, values in enumerate(ratios.values()):
        values = np.asarray(values, dtype=float)
        ax.bar(k, np.median(values), color="0.85", edgecolor="0.4")
        ax.plot(k + np.linspace(-0.25, 0.25, len(values)), values, "o", ms=3, color="tab:blue")
    if goal is not None:
        ax.axhline(goal, color="tab:red", ls=":", lw=1, label=f"goal ≤ {goal}×")
        ax.legend(fontsize=8)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(range(len(ratios)), list(ratios), fontsize=8)
    ax.set_ylabel("latency / shortest path")
    return fig


def _headings(path: np.ndarray) -> np.ndarray:
    """The robot faces the direction of its last move (the first frame: of its first move)."""
    step = np.diff(path, axis=0)
    angles = np.arctan2(step[:, 1], step[:, 0])
    return np.concatenate([angles[:1], angles]) if len(angles) else np.zeros(len(path))


def animate_trial(result: NavigationResult, trial: int = -1, max_frames: int = 60, interval: int = 150):
    """A matplotlib ``FuncAnimation`` of one trial: the top view with the path so far, and the camera's panorama.

    Call ``.to_jshtml()`` on it in a notebook. At most ``max_frames`` frames (long trials are subsampled).
    """
    from matplotlib.animation import FuncAnimation

    from rlcourse.navigation.experiment import make_env

    env = make_env(result.config, result.functions)
    path = result.trajectories[trial]
    headings = _headings(path)
    frames = np.unique(np.linspace(0, len(path) - 1, min(max_frames, len(path))).astype(int))
    fig = Figure(figsize=(5.5, 5.6), layout="constrained")
    top, bottom = fig.subplots(2, 1, height_ratios=[4, 1])
    _draw_layout(top, env.arena.layout)
    (trail,) = top.plot([], [], "-", color="tab:red", lw=1.2)
    robot = Circle(path[0], env.arena.robot_radius, color="tab:red", alpha=0.8)
    top.add_patch(robot)
    (gaze,) = top.plot([], [], "-", color="k", lw=2)
    title = top.set_title("")
    image = bottom.imshow(
        env.view(),
        cmap="gray",
        vmin=0,
        vmax=1,
        aspect="auto",
        extent=(result.config.fov_deg / 2, -result.config.fov_deg / 2, -0.5, 0.5),
    )
    bottom.set_yticks([]), bottom.set_xlabel("azimuth relative to gaze (°)")

    def draw(k: int):
        env.arena.place(path[k], headings[k])
        trail.set_data(path[: k + 1, 0], path[: k + 1, 1])
        robot.center = tuple(path[k])
        tip = path[k] + 2 * env.arena.robot_radius * np.array([np.cos(headings[k]), np.sin(headings[k])])
        gaze.set_data([path[k, 0], tip[0]], [path[k, 1], tip[1]])
        image.set_data(env.view())
        number = trial % len(result.trajectories) + 1
        title.set_text(f"trial {number}, step {k} of {len(path) - 1}")
        return trail, robot, gaze, image, title

    return FuncAnimation(fig, draw, frames=frames, interval=interval, blit=False)


def plot_trial_frames(result: NavigationResult, trial: int = -1, n_frames: int = 4) -> Figure:
    """A strip of ``n_frames`` snapshots of one trial (top view with the path so far), for print."""
    path = result.trajectories[trial]
    layout = load_layout(result.config.layout)
    frames = np.unique(np.linspace(0, len(path) - 1, n_frames).astype(int))
    fig = Figure(figsize=(3.2 * len(frames), 2.8), layout="constrained")
    for ax, k in zip(np.atleast_1d(fig.subplots(1, len(frames))), frames):
        _draw_layout(ax, layout)
        ax.plot(path[: k + 1, 0], path[: k + 1, 1], "-", color="tab:red", lw=1.2)
        ax.add_patch(Circle(path[k], 2.75, color="tab:red", alpha=0.8))
        ax.set_title(f"step {k}", fontsize=9)
        ax.set_xlabel(""), ax.set_ylabel("")
    return fig
