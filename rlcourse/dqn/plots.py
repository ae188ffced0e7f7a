"""Figures of lecture part 4 (DQN). Every function returns a matplotlib Figure."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from rlcourse.dqn.train import TrainResult


def _band(ax, x: np.ndarray, runs: np.ndarray, label: str, color=None) -> None:
    """Mean over runs (rows) with a min–max band; NaN marks a run that had already stopped."""
    with warnings.catch_warnings():  # all-NaN columns (every run stopped) are simply not drawn
        warnings.simplefilter("ignore", RuntimeWarning)
        mean, low, high = (f(runs, axis=0) for f in (np.nanmean, np.nanmin, np.nanmax))
    (line,) = ax.plot(x, mean, label=f"{label} (n={len(runs)})", color=color)
    if len(runs) > 1:
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2, linewidth=0)


def _on_grid(steps: np.ndarray, values: np.ndarray, grid: np.ndarray, hold: bool) -> np.ndarray:
    """Values of one run on a common step grid; after its last point: held (hold) or NaN."""
    if len(steps) == 0:
        return np.full(len(grid), np.nan)
    out = np.interp(grid, steps, values)
    if not hold:
        out[grid > steps[-1]] = np.nan
    return out


def plot_return_curves(
    groups: Mapping[str, Sequence[TrainResult]],
    which: str = "eval",
    threshold: float | None = 475.0,
    title: str | None = None,
) -> Figure:
    """Return vs environment steps, mean and min–max band over seeds, one curve per group.

    ``which="eval"``: mean greedy return at the evaluation points (a run stopped when solved
    keeps its last value); ``which="train"``: return of the training (ε-greedy) episodes.
    """
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    for label, results in groups.items():
        steps = [r.eval_steps if which == "eval" else r.episode_end_steps for r in results]
        total = max(int(st[-1]) if len(st) else r.config.total_steps for st, r in zip(steps, results))
        grid = np.linspace(0, total, 101)[1:]  # up to the last step any run reached
        if which == "eval":
            runs = np.array([_on_grid(r.eval_steps, r.eval_returns, grid, hold=True) for r in results])
        else:
            runs = np.array([_on_grid(r.episode_end_steps, r.episode_returns, grid, hold=False) for r in results])
        _band(ax, grid, runs, label)
    if threshold is not None:
        ax.axhline(threshold, color="k", linestyle=":", linewidth=1, label=f"solved ({threshold:g})")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("greedy return" if which == "eval" else "training episode return")
    ax.set_title(title or ("greedy evaluation" if which == "eval" else "training episodes"))
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_q_estimates(
    groups: Mapping[str, Sequence[TrainResult]],
    reference: float | None = None,
    title: str | None = None,
    symlog: bool = False,
) -> Figure:
    """Average max_a Q(s, a) over the fixed states vs steps (e.g. DQN vs double DQN).

    ``reference`` draws a dashed line, e.g. 1/(1 − γ): the value of never falling when the
    time limit is not part of the state (truncation bootstraps). ``symlog``: linear up to the
    reference (or 100), logarithmic above, so that diverging estimates fit beside sane ones.
    """
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    for label, results in groups.items():
        grid = results[0].q_steps
        runs = np.array([_on_grid(r.q_steps, r.mean_max_q, grid, hold=False) for r in results])
        _band(ax, grid, runs, label)
    if reference is not None:
        ax.axhline(reference, color="k", linestyle="--", linewidth=1, label=f"reference {reference:g}")
    ax.set_xlabel("environment steps")
    if symlog:
        linthresh = reference or 100.0
        top = max(
            linthresh, max(float(np.nanmax(r.mean_max_q)) for rs in groups.values() for r in rs if len(r.mean_max_q))
        )
        ax.set_yscale("symlog", linthresh=linthresh)
        decades = [10.0**k for k in range(int(np.log10(linthresh)) + 1, int(np.log10(top)) + 2)]
        ax.set_yticks(
            [0.0, linthresh / 2, linthresh, *decades], [f"{v:g}" for v in (0.0, linthresh / 2, linthresh, *decades)]
        )
        ax.set_ylim(bottom=0.0)
    ax.set_ylabel("average max$_a$ Q(s, a) on fixed states")
    ax.set_title(title or "Q estimates")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_overestimation_toy(toy: dict) -> Figure:
    """Bias of the target vs number of actions m: single max, double estimator, γε(m−1)/(m+1)."""
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    m = toy["n_actions"]
    ax.plot(m, toy["analytic"], "k-", label=r"$\gamma\epsilon\,(m-1)/(m+1)$")
    ax.errorbar(m, toy["single"], yerr=2 * toy["se_single"], fmt="o", label="max (Q-learning), MC")
    ax.errorbar(m, toy["double"], yerr=2 * toy["se_double"], fmt="s", label="double estimator, MC")
    ax.axhline(0.0, color="gray", linewidth=0.5)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("number of actions m")
    ax.set_ylabel("mean target bias")
    ax.set_title(f"noise U(−ε, ε), ε = {toy['epsilon']:g}, γ = {toy['gamma']:g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
