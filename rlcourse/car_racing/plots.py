"""Figures of lecture 07 (from pixels to actions). Each returns a matplotlib Figure that pyplot does not hold (nothing
is shown twice in a notebook, nothing stays open)."""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence

import numpy as np
import torch
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from rlcourse.car_racing.results import REPORT_DROPOUT_TABLES, AgentRuns, TrainingLog
from rlcourse.car_racing.wrappers import (
    GAUSS_3X3,
    SOBEL_X,
    Crop,
    GrassPenalty,
    _convolve3,
    canny_edges,
    grayscale,
    is_green,
)
from rlcourse.dqn.core import hard_update, polyak_update

_CROP_DEFAULTS = inspect.signature(Crop.__init__).parameters
CROP = tuple(_CROP_DEFAULTS[k].default for k in ("top", "left", "height", "width"))  # the Crop wrapper's default
_GRASS_DEFAULTS = inspect.signature(GrassPenalty.__init__).parameters
GRASS_BOX = _GRASS_DEFAULTS["center"].default  # the car's pixel (row, column)
GRASS_THRESHOLD = _GRASS_DEFAULTS["threshold"].default


def _box(ax, top: int, left: int, height: int, width: int, colour: str, label: str | None = None) -> None:
    ax.add_patch(Rectangle((left - 0.5, top - 0.5), width, height, fill=False, ec=colour, lw=1.5, label=label))


def _image(ax, image: np.ndarray, title: str, cmap: str | None = None) -> None:
    ax.imshow(image, cmap=cmap, interpolation="nearest", vmin=0, vmax=255 if image.max() > 1 else 1)
    ax.set_title(title, fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])


def gradient_magnitude(gray: np.ndarray) -> np.ndarray:
    """I = √(I_x² + I_y²) of the blurred image, the quantity the report's hysteresis thresholds compare (Ch. 7.1.4,
    the same pieces as :func:`~rlcourse.car_racing.wrappers.canny_edges`)."""
    h = _convolve3(gray.astype(float), GAUSS_3X3)
    return np.hypot(_convolve3(h, SOBEL_X[::-1, ::-1]), _convolve3(h, SOBEL_X.T[::-1, ::-1]))


def plot_preprocessing(
    frame: np.ndarray, thresholds: Sequence[tuple[float, float]] = ((150.0, 250.0), (50.0, 100.0))
) -> Figure:
    """One 96 × 96 RGB frame through the report's pipeline. Top: the frame (crop in yellow, grass box in red),
    grayscale (Eq. 7.1), the 84 × 84 crop. Bottom: the gradient magnitude of the crop that the thresholds compare,
    and the Canny edge compression (Ch. 7.1) at each (low, high) pair of ``thresholds`` (the first: the report's)."""
    gray = grayscale(frame)
    top, left, h, w = CROP
    crop = gray[top : top + h, left : left + w]
    fig = Figure(figsize=(4 * max(3, 1 + len(thresholds)), 8))
    axes = fig.subplots(2, max(3, 1 + len(thresholds)))
    _image(axes[0, 0], frame, "RGB frame 96 × 96 × 3")
    _box(axes[0, 0], top, left, h, w, "yellow", "84 × 84 crop")
    (r, c) = GRASS_BOX
    _box(axes[0, 0], r - 6, c - 5, 13, 11, "red", "grass box 13 × 11")
    axes[0, 0].legend(loc="upper center", fontsize=8, bbox_to_anchor=(0.5, -0.01), ncol=2, frameon=False)
    _image(axes[0, 1], gray, "grayscale 96 × 96 (8 bits a pixel)", "gray")
    _image(axes[0, 2], crop, "crop 84 × 84: the indicator bar is gone", "gray")
    magnitude = gradient_magnitude(crop)
    im = axes[1, 0].imshow(magnitude, cmap="viridis", interpolation="nearest")
    axes[1, 0].set_title("gradient magnitude I of the crop", fontsize=10)
    axes[1, 0].set_xticks([])
    axes[1, 0].set_yticks([])
    fig.colorbar(im, ax=axes[1, 0], fraction=0.046, pad=0.04)
    for ax, (low, high) in zip(axes[1, 1:], thresholds):
        edges = canny_edges(crop, low, high)
        _image(ax, edges, f"edges at low {low:g}, high {high:g}: 1 bit ({edges.mean():.1%} on)", "gray")
    for ax in [*axes[0, 3:], *axes[1, 1 + len(thresholds) :]]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


def plot_grass_detection(frames: Mapping[str, np.ndarray]) -> Figure:
    """Per frame: the frame with the 13 × 11 box around the car, and the box enlarged with its green pixels marked;
    the title says the count and the verdict (> 44 green pixels: on grass)."""
    r, c = GRASS_BOX
    rows, cols = slice(r - 6, r + 7), slice(c - 5, c + 6)  # GrassPenalty's box
    fig = Figure(figsize=(3.2 * len(frames) * 2, 3.6))
    axes = fig.subplots(1, 2 * len(frames))
    for i, (name, frame) in enumerate(frames.items()):
        green = is_green(frame[rows, cols])
        n = int(green.sum())
        verdict = "on grass" if n > GRASS_THRESHOLD else "on the road"
        _image(axes[2 * i], frame, name)
        _box(axes[2 * i], rows.start, cols.start, 13, 11, "red")
        box = frame[rows, cols].copy()
        box[green] = (255, 0, 255)
        _image(axes[2 * i + 1], box, f"{n} of 143 green (> {GRASS_THRESHOLD}?): {verdict}")
    fig.suptitle("grass detection: green pixels (magenta) in the 13 × 11 box around the car", fontsize=11)
    fig.tight_layout()
    return fig


def plot_renderer_comparison(gymnasium_frame: np.ndarray, our_frame: np.ndarray) -> Figure:
    """gymnasium's frame, ours, and |ours − gymnasium's| (the largest over R, G, B) per pixel."""
    diff = np.abs(our_frame.astype(int) - gymnasium_frame.astype(int)).max(axis=-1)
    fig = Figure(figsize=(11, 3.8))
    axes = fig.subplots(1, 3)
    _image(axes[0], gymnasium_frame, "gymnasium (pygame, 1000 × 800 → 96 × 96)")
    _image(axes[1], our_frame, "ours (sampled polygons, numba)")
    im = axes[2].imshow(diff, cmap="magma", vmin=0, vmax=max(int(diff.max()), 1), interpolation="nearest")
    axes[2].set_title(f"|difference|: {np.mean(diff == 0):.1%} of pixels equal", fontsize=10)
    axes[2].set_xticks([])
    axes[2].set_yticks([])
    fig.colorbar(im, ax=axes[2], fraction=0.046, pad=0.04, label="levels (of 255)")
    fig.tight_layout()
    return fig


def plot_dropout_tables(tables: Mapping[float, Mapping[str, tuple[float, float]]] = REPORT_DROPOUT_TABLES) -> Figure:
    """The report's Tables 6.1–6.3 as bars: mean score ± standard deviation over 100 random tracks, per training
    environment and dropout rate; the 900 line is OpenAI's 'solved'."""
    envs = list(dict.fromkeys(e for table in tables.values() for e in table))
    fig = Figure(figsize=(7.5, 4))
    ax = fig.subplots()
    width = 0.8 / len(tables)
    for k, (rate, table) in enumerate(tables.items()):
        x = [envs.index(e) + (k - (len(tables) - 1) / 2) * width for e in table]
        means, sds = zip(*table.values())
        ax.bar(x, means, width, yerr=sds, capsize=3, label=f"dropout {rate:.0%}", color=f"C{k}")
        for xi, m in zip(x, means):
            ax.text(xi, 705, f"{m:.0f}", ha="center", fontsize=8, color="white", fontweight="bold")
    ax.axhline(900, color="k", ls=":", lw=1, label="solved: 900")
    ax.set_xticks(range(len(envs)), [f"trained on {e}" for e in envs])
    ax.set_ylim(700, 1000)
    ax.set_ylabel("score on 100 random tracks (mean ± sd)")
    ax.set_title("the DQN report's Tables 6.1–6.3 (its numbers; not reproduced here)", fontsize=10)
    ax.legend(fontsize=8, loc="upper left", ncol=4)
    fig.tight_layout()
    return fig


def track_targets(online: np.ndarray, tau: float, period: int) -> dict[str, np.ndarray]:
    """A target network's weight under both update rules while the online weight follows ``online`` (one value per
    update): hard copies every ``period`` updates (:func:`~rlcourse.dqn.core.hard_update`), and the soft update
    θ' ← (1 − τ) θ' + τ w after every one (:func:`~rlcourse.dqn.core.polyak_update`), on one-weight networks."""
    w, hard, soft = (torch.nn.Linear(1, 1, bias=False) for _ in range(3))
    for net in (w, hard, soft):
        net.requires_grad_(False).weight.fill_(float(online[0]))
    out = {"hard": np.empty(len(online)), "soft": np.empty(len(online))}
    for t, value in enumerate(online):
        w.weight.fill_(float(value))
        if t % period == 0:
            hard_update(hard, w)
        polyak_update(soft, w, tau)
        out["hard"][t], out["soft"][t] = float(hard.weight), float(soft.weight)
    return out


def plot_target_updates(online: np.ndarray, tau: float = 0.01, period: int = 100) -> Figure:
    """The online weight, its hard-copied target and its soft (Polyak) target over updates (:func:`track_targets`)."""
    tracked = track_targets(online, tau, period)
    fig = Figure(figsize=(7.5, 3.6))
    ax = fig.subplots()
    t = np.arange(len(online))
    ax.plot(t, online, color="0.6", lw=0.8, label="online weight w (noisy SGD)")
    ax.plot(t, tracked["hard"], color="C0", lw=2, label=f"hard copy every {period} updates")
    ax.plot(t, tracked["soft"], color="C3", lw=2, label=f"soft update, τ = {tau:g} (time constant ≈ {1 / tau:.0f})")
    ax.set_xlabel("update")
    ax.set_ylabel("weight")
    ax.set_title("target networks: θ' jumps (hard) or follows smoothly (soft)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _spread(ax, x, runs: np.ndarray, label: str, colour: str) -> None:
    for run in runs:
        ax.plot(x, run, color=colour, lw=0.7, alpha=0.35)
    ax.plot(x, runs.mean(axis=0), color=colour, lw=2.2, label=label)


def plot_ddpg_curves(
    runs: AgentRuns, solved: float = -200.0, reference: tuple[float, float] = (-152.1, 94.3)
) -> Figure:
    """DDPG on Pendulum-v1: the return of μ (no noise) at each evaluation, per seed (thin) and their mean (thick),
    beside the training episodes' returns (with exploration noise); -200 counts as solved, and rl-zoo's DDPG at
    20 000 steps (mean ± sd) is drawn where it was measured."""
    n = len(runs.seeds)
    fig = Figure(figsize=(12, 4))
    left, right = fig.subplots(1, 2, sharey=True)
    _spread(left, runs.eval_steps, runs.eval_returns, f"mean of {n} seeds", "C0")
    left.errorbar([runs.eval_steps[-1] * 1.02], [reference[0]], yerr=[reference[1]], fmt="D", color="k", capsize=4,
                  label=f"rl-zoo DDPG at 20 k: {reference[0]:g} ± {reference[1]:g}")  # fmt: skip
    left.set_title(f"greedy μ(s), {runs.eval_episodes} evaluation episodes", fontsize=10)
    _spread(right, runs.episode_end_steps, runs.episode_returns, f"mean of {n} seeds", "C1")
    right.set_title("training episodes (μ(s) + Gaussian noise)", fontsize=10)
    for ax in (left, right):
        ax.axhline(solved, color="k", ls=":", lw=1, label=f"solved: {solved:g}")
        ax.set_xlabel("environment steps")
        ax.legend(fontsize=8, loc="lower right")
    left.set_ylabel("return (200 steps)")
    fig.suptitle("DDPG on Pendulum-v1 (loaded from data/car_racing/results.npz)", fontsize=11)
    fig.tight_layout()
    return fig


def plot_ga_curves(runs: AgentRuns, solved: float = 500.0) -> Figure:
    """The genetic algorithm on CartPole-v1: per generation, the fittest individual's fitness per seed (thin), the
    mean over seeds of it (thick) and of the population's mean fitness (dashed)."""
    n, generations = runs.best_fitness.shape
    g = np.arange(1, generations + 1)
    fig = Figure(figsize=(7.5, 4))
    ax = fig.subplots()
    _spread(ax, g, runs.best_fitness, f"fittest of {runs.ga_population}, mean of {n} seeds", "C2")
    ax.plot(g, runs.mean_fitness.mean(axis=0), "--", color="C2", lw=1.5, label="population mean, mean of seeds")
    ax.axhline(solved, color="k", ls=":", lw=1, label=f"episode cap: {solved:g}")
    ax.set_xlabel("generation")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel(f"fitness: mean return of {runs.ga_episodes} episodes")
    ax.set_title("genetic algorithm on CartPole-v1, no gradient (loaded)", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def plot_training_log(log: TrainingLog, solved: float = 900.0) -> Figure:
    """The shipped pixel DQN's learning curve from its training log: the mean training return (ε-greedy, dropout
    active) of the episodes ending in each stretch of agent steps, and the mean loss there."""
    fig = Figure(figsize=(12, 3.8))
    left, right = fig.subplots(1, 2)
    done = np.isfinite(log.mean_return)
    left.plot(log.step_ends[done], log.mean_return[done], "o-", color="C0", label="mean training return")
    if np.nanmax(log.mean_return) >= solved / 2:  # else the line would flatten the curve: say where it is
        left.axhline(solved, color="k", ls=":", lw=1, label=f"solved: {solved:g} (greedy, 100 tracks)")
    else:
        left.text(0.02, 0.95, f"solved = {solved:g} (greedy, 100 tracks): far above this axis", fontsize=8,
                  transform=left.transAxes, va="top")  # fmt: skip
    left.set_xlabel("agent steps (4 frames each)")
    left.set_ylabel("return per episode")
    left.set_title("training episodes (ε-greedy)", fontsize=10)
    left.legend(fontsize=8)
    has_loss = np.isfinite(log.mean_loss)
    right.plot(log.step_ends[has_loss], log.mean_loss[has_loss], "o-", color="C1")
    right.set_xlabel("agent steps")
    right.set_ylabel("mean Huber loss")
    right.set_title("TD loss", fontsize=10)
    fig.suptitle(f"the shipped pixel DQN, {int(log.step_ends[-1]):,} agent steps so far", fontsize=11)
    fig.tight_layout()
    return fig


def format_dropout_comparison(measured: Mapping[str, Sequence[float]] | None = None) -> str:
    """The report's Tables 6.1–6.3 as text, one row per training environment, with a column of ours where measured
    (``measured[env]`` = (mean, sd)); '–' where neither exists."""
    envs = list(dict.fromkeys(e for table in REPORT_DROPOUT_TABLES.values() for e in table))
    head = "".join(f"{f'dropout {r:.0%}':>18s}" for r in REPORT_DROPOUT_TABLES)
    lines = [f"{'trained on':16s}{head}{'ours (50 %)':>18s}"]
    for e in envs:
        cells = [REPORT_DROPOUT_TABLES[r].get(e) for r in REPORT_DROPOUT_TABLES]
        ours = (measured or {}).get(e)
        row = "".join(f"{f'{c[0]:.2f} ± {c[1]:.2f}' if c else '–':>18s}" for c in [*cells, ours])
        lines.append(f"{e:16s}{row}")
    return "\n".join(lines)
