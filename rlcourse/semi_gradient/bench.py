"""Benchmark of lecture part 2: Baird's divergence, A-split fixed points, A-presplit, tabular limit, lecture time.

``rlcourse bench semi_gradient`` prints every figure beside the published value it reproduces.
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import rlcourse  # noqa: F401  (registers the environments)
from rlcourse.bench import Figure
from rlcourse.semi_gradient.asplit import APresplitEnv, ASplitEnv, fixed_points, run_td, tail_average
from rlcourse.semi_gradient.baird import W0, baird_features, run_dp, run_off_policy_td
from rlcourse.semi_gradient.tabular_limit import tabular_limit_gaps

LECTURE = Path(__file__).resolve().parents[2] / "lectures" / "02_semi_gradient.ipynb"


def _within(value: float, reference: float, rel: float) -> bool:
    return abs(value - reference) <= rel * abs(reference)


def _baird(n_seeds: int) -> list[Figure]:
    dp = run_dp(sweeps=1000)[-1, 7]
    td = np.array([run_off_policy_td(steps=1000, seed=s)[-1, 7] for s in range(n_seeds)])
    x, v0 = baird_features(), np.abs(baird_features() @ W0).max()
    contrast = {
        "on-policy semi-gradient DP (b under its own distribution)": run_dp(sweeps=1000, on_policy=True)[-1],
        "full-gradient (residual) DP under π": run_dp(sweeps=1000, gradient="full")[-1],
        "on-policy semi-gradient TD, seed 0": run_off_policy_td(steps=1000, seed=0, on_policy=True)[-1],
    }
    q05, q50, q95 = np.quantile(td, [0.05, 0.5, 0.95])
    figures = [
        Figure(
            "Baird w8 after 1000 sweeps, semi-gradient DP",
            dp,
            "",
            "within 10% of 335",
            "S&B Fig. 11.2 (right): ~335",
            _within(dp, 335, 0.10),
        ),
        Figure(
            "Baird w8 after 1000 steps, off-policy semi-gradient TD, seed 0",
            td[0],
            "",
            "",
            "S&B Fig. 11.2 (left), one run: ~345",
        ),
        Figure(
            f"Baird w8 after 1000 steps, off-policy semi-gradient TD, mean of seeds 0-{n_seeds - 1}",
            td.mean(),
            "",
            "within 10% of 345" if n_seeds >= 100 else "(>= 100 seeds)",
            "S&B Fig. 11.2 (left): ~345",
            _within(td.mean(), 345, 0.10) if n_seeds >= 100 else None,
        ),
        Figure(f"  same, median (5%-95% of runs: {q05:.0f}-{q95:.0f})", q50, "", "", "one run varies widely"),
        Figure("  same, share of single runs within 10% of 345", float(np.mean(np.abs(td - 345) <= 34.5)), ""),
    ]
    figures += [
        Figure(
            f"Baird max|v| after 1000 (contrast: {name})",
            float(np.abs(x @ w).max()),
            "",
            f"< {v0:.0f} (max|v| at w0)",
            "bounded (then v -> 0 only slowly)",
            float(np.abs(x @ w).max()) < v0,
        )
        for name, w in contrast.items()
    ]
    return figures


def _asplit(episodes: int, seeds: range) -> list[Figure]:
    figures = []
    exact = fixed_points(ASplitEnv())
    for kind, ref in (("semi", (1.0, 0.0)), ("full", (0.75, 0.25))):
        bc = exact[kind][1:]
        figures.append(
            Figure(
                f"A-split exact expected-update fixed point, {kind}: v(B), v(C) = {bc[0]:.4f}, {bc[1]:.4f}",
                float(np.abs(bc - ref).max()),
                "max error",
                "<= 1e-9",
                f"S&B Ex. 11.2: B = {ref[0]}, C = {ref[1]}",
                np.abs(bc - ref).max() <= 1e-9,
            )
        )
    for kind, ref in (("semi", (1.0, 0.0)), ("full", (0.75, 0.25))):
        est = np.array(
            [tail_average(run_td(gym.make("rlcourse/ASplit-v0"), kind, episodes, 0.02, seed=s))[1:] for s in seeds]
        )
        err = float(np.abs(est - ref).max())
        figures.append(
            Figure(
                f"A-split sampled TD ({kind}, α=0.02, {episodes} episodes, mean of 2nd half, seeds "
                f"{seeds.start}-{seeds.stop - 1}): v(B), v(C) = {est[:, 0].mean():.3f}, {est[:, 1].mean():.3f}",
                err,
                "max error over seeds",
                "<= 0.02",
                f"S&B Ex. 11.2: B = {ref[0]}, C = {ref[1]}",
                err <= 0.02,
            )
        )
    truth = np.array([1.0, 0.0, 1.0, 0.0])
    for kind in ("semi", "full"):
        w = run_td(gym.make("rlcourse/APresplit-v0", aliased=False), kind, max(episodes, 2000), 0.02, seed=0)[-1]
        err = float(np.abs(w - truth).max())
        figures.append(
            Figure(
                f"A-presplit, tabular (A1, A2 distinct), sampled {kind}, seed 0: max error vs true values",
                err,
                "",
                "<= 0.02",
                "deterministic: δ = 0 reachable, both exact",
                err <= 0.02,
            )
        )
    aliased = fixed_points(APresplitEnv(aliased=True))
    for kind in ("semi", "full", "bellman"):
        a, b, c = aliased[kind]
        figures.append(
            Figure(
                f"A-presplit, aliased (S&B §11.6), exact {kind}: v(A), v(B), v(C) = {a:.3f}, {b:.3f}, {c:.3f}",
                b,
                "v(B)",
                "",
                "S&B: semi B = 1; residual gradients B = 3/4 (same as A-split)",
            )
        )
    return figures


def _tabular_limit(n_transitions: int) -> list[Figure]:
    r = tabular_limit_gaps(n_transitions=n_transitions, seed=0)
    sigma = f"σ = {r.widths[-1]:.2g} spacings, {n_transitions} random transitions, seed 0"
    return [
        Figure(
            f"tabular limit: semi-gradient gap to SARSA at {sigma}",
            r.semi[-1],
            "",
            "<= 1e-9",
            "lecture theorem: semi-gradient -> SARSA",
            r.semi[-1] <= 1e-9,
        ),
        Figure(
            f"tabular limit: full-gradient gap to SARSA at {sigma}",
            r.full[-1],
            "",
            f"finite, = α γ max|δ| = {r.full_limit:.4g}",
            "lecture theorem: full gradient does not",
            abs(r.full[-1] - r.full_limit) <= 1e-9 and r.full[-1] > 0.1,
        ),
        Figure(
            "  same, in row a when a = a' / when a ≠ a'",
            r.full_row_same[-1],
            f"/ {r.full_row_other[-1]:.2g}",
            "",
            "the difference is visible when a = a'",
        ),
    ]


def _lecture_time() -> list[Figure]:
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(LECTURE, as_version=4)
    start = time.perf_counter()
    NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(LECTURE.parent)}}
    ).execute()
    seconds = time.perf_counter() - start
    return [
        Figure("lecture 02_semi_gradient.ipynb execution time (nbclient)", seconds, "s", "<= 30", "", seconds <= 30)
    ]


def run(quick: bool = False) -> list[Figure]:
    figures = _baird(n_seeds=10 if quick else 100)
    figures += _asplit(episodes=1000 if quick else 5000, seeds=range(1) if quick else range(5))
    figures += _tabular_limit(n_transitions=20 if quick else 200)
    if not quick and LECTURE.exists():
        figures += _lecture_time()
    return figures
