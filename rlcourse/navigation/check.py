"""The learning check of ex6 q6: the robot navigates with a student's pieces, faster with the ring.

Everything runs in the checker's process: the lecture's experiment
(:func:`rlcourse.navigation.experiment.run_experiment`: the arena, the camera, the random streams, the
view and action cells, SARSA(λ)) with fixed seeds, with ring generalisation and without it (the "no_ring"
ablation), and the verdict. Only the student's four pieces run in the student's process, called over the
wire for every view and step by :func:`wired_functions` (the :func:`amplitudes_probe` and
:func:`ring_step_probe` there only call the student's function and return its raw output). :func:`verdict`
decides:

1. the latency falls: median over seeds of  mean(latency of trials 1..EARLY) / mean(latency of the last LATE)
   ≥ FACTOR (with the ring);
2. the ring helps: Σ latency over the seeds and trials is smaller with the ring than without it.

How robust the ring half is: with the reference over seeds 0–19 the ring run took fewer steps in 15 of
20 seeds, and 89 % of all sets of four seeds pass rule 2; with three seeds 85 %. A correct solution that
differs from the reference in the last bits gives the same latencies here (the environment stores the
responses as float32), so the fixed seeds decide as they do for the reference.

The student's ``best_rotation`` is not used here: the experiment would call it once per view cell and
step (≈ 500 cells × 2 000 steps), minutes per trial; views are matched by the library's FFT over all
cells, which computes the same shifts and distances (ex6 q3 checks ``best_rotation`` on camera views).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from rlcourse.grading.checks import expect
from rlcourse.grading.wire import student_ref
from rlcourse.navigation.experiment import NavigationConfig, ablation, run_experiment

Q6_FUNCTIONS = ("gabor_kernel", "gabor_amplitudes", "should_recruit", "ring_update")
# Spelled out, so that the thresholds below (measured with exactly this configuration) do not move when the
# library's defaults are tuned; re-measure (measure_reference) before changing it.
LEARNING_CONFIG = NavigationConfig(
    layout="empty",
    n_trials=20,
    exploration_steps=600,
    max_trial_steps=400,
    fov_deg=360.0,
    n_locations=45,
    n_wavelengths=10,
    n_orientations=20,
    sigma=0.15,
    threshold=0.2,
    min_active=10,
    align=True,
    recruit_in_trials=False,
    width=3.0,
    alpha=0.5,
    gamma=0.9,
    lam=0.9,
    method="sarsa",
    policy="softmax",
    epsilon=0.1,
    epsilon_final=None,
    width_final=None,
    neighbours=1.0,
    trace="replacing",
    beta=10.0,
    beta_final=100.0,
    step_reward=-0.02,
)
LEARNING_SEEDS = (0, 1, 3)  # seeds 0-3 without seed 2, the slowest (41 % of the steps): both rules still hold for
# the reference, and a correct solution gives its latencies (see above)
MAX_TRIAL_STEPS = LEARNING_CONFIG.max_trial_steps
EARLY = 5  # the first trials ...
LATE = 5  # ... against the last ones
FACTOR = 5.0  # the reference passes it in every set of 4 of seeds 0-19
RING_RULE = "the total latency of the 20 trials over all seeds is smaller with the ring than without it."
# The reference's figures under these rules are `rlcourse bench navigation`'s (data/bench/navigation.json); a conjugate
# kernel, a ring_update built with np.outer and a per-location loop for the amplitudes give the same latencies (the
# environment stores the responses as float32).


# ---------------------------------------------------------------- the student's process: probes that only relay

_BANK: dict = {}  # the bank's kernels and locations, sent once per question by :func:`wired_functions`


def amplitudes_probe(
    gabor_amplitudes: Callable,
    image: np.ndarray,
    kernels: np.ndarray | None = None,
    locations: np.ndarray | None = None,
):
    """The raw output of ``gabor_amplitudes(image, kernels, locations)``; kernels and locations given are kept
    for the later calls, which send the image only (the 200 kernels 17 x 17 are 0.9 MB)."""
    if kernels is not None:
        _BANK.update(kernels=kernels, locations=locations)
    return gabor_amplitudes(image, _BANK["kernels"], _BANK["locations"])


def ring_step_probe(
    ring_update: Callable, shape: tuple, activity: np.ndarray, action: int, delta: float, alpha: float, width: float
):
    """The raw output of ``ring_update(np.zeros(shape), activity, action, delta, alpha, width)``: the zero
    weights are built here instead of being sent."""
    return ring_update(np.zeros(shape), activity, action, delta, alpha, width)


# ---------------------------------------------------------------- the checker's process: the pieces over the wire


def _expect_array(got, shape: tuple, call: str, name: str, kinds: str = "iuf") -> np.ndarray:
    """``got`` as an array of ``shape`` with finite entries of a numeric kind, or a failed check saying why."""
    array = np.asarray(got) if isinstance(got, (np.ndarray, list, tuple)) else None
    what = f"{got!r:.60}" if array is None else f"an array of shape {array.shape}, dtype {array.dtype}"
    if array is not None and array.dtype.kind in kinds and array.shape == shape:
        what += " with a non-finite entry"
    expect(
        array is not None and array.dtype.kind in kinds and array.shape == shape and np.isfinite(array).all(),
        f"the experiment needs an array of shape {shape} with finite {'complex ' if 'c' in kinds else ''}"
        f"numbers, got {what}",
        call=f"the q6 experiment called your {call}",
        hint=f"{name} must work on the experiment's inputs too (q1-q5 check it on smaller ones)",
    )
    return array


def wired_functions(student) -> dict[str, Callable]:
    """Callables for ``run_experiment(functions=...)`` that call the student's pieces over the wire.

    Each returned value is checked (shape, kind, finite) before the experiment uses it. gabor_amplitudes
    goes through :func:`amplitudes_probe` (the bank's kernels travel once), ring_update on the all-zero
    weights of the experiment's step G φ through :func:`ring_step_probe` (the zeros are not sent).
    """
    sent = {}

    def gabor_kernel(size, wavelength, orientation, sigma):
        call = f"gabor_kernel({size}, {wavelength:.4g}, {orientation:.4g}, {sigma:.4g})"
        return _expect_array(
            student.gabor_kernel(size, wavelength, orientation, sigma), (size, size), call, "gabor_kernel", kinds="iufc"
        )

    def gabor_amplitudes(image, kernels, locations):
        bank = () if sent.get("kernels") is kernels else (kernels, locations)
        got = student.run("rlcourse.navigation.check:amplitudes_probe", student_ref("gabor_amplitudes"), image, *bank)
        sent["kernels"] = kernels
        return _expect_array(
            got,
            (len(locations), len(kernels)),
            f"gabor_amplitudes(a {image.shape[0]} x {image.shape[1]} camera image, "
            f"{len(kernels)} kernels {kernels.shape[1]} x {kernels.shape[2]}, "
            f"{len(locations)} locations)",
            "gabor_amplitudes",
        )

    def should_recruit(activities, threshold, min_active):
        got = student.should_recruit(activities, threshold, min_active)
        expect(
            isinstance(got, (bool, np.bool_))
            or (isinstance(got, np.ndarray) and got.shape == () and got.dtype == bool),
            f"expected True or False, got {got!r:.40}",
            hint="return a bool",
            call=f"the q6 experiment called your should_recruit({len(activities)} activities, {threshold:g}, "
            f"{min_active})",
        )
        return bool(got)

    def ring_update(weights, activity, action, delta, alpha, width):
        expect(
            len(activity) > 0,
            "no view cell was recruited while exploring (the trials learn on view cells only): the robot cannot learn",
            call="the q6 experiment's exploration with your should_recruit",
            hint="should_recruit must say True while there are no cells yet (q4)",
        )
        if weights.any():
            got = student.ring_update(weights, activity, action, delta, alpha, width)
        else:
            got = student.run(
                "rlcourse.navigation.check:ring_step_probe",
                student_ref("ring_update"),
                weights.shape,
                activity,
                action,
                delta,
                alpha,
                width,
            )
        call = f"ring_update(weights {weights.shape}, activity ({len(activity)},), {action}, {delta:g}, {alpha:g}, {width:g})"
        step = _expect_array(got, weights.shape, call, "ring_update")
        expect(
            not np.array_equal(step, weights) or delta * alpha == 0 or not np.any(activity),
            "the experiment's step G phi = ring_update(0, phi, a, 1, kappa, width) came back unchanged although phi "
            "and alpha * delta are not 0: no weight can ever change, so the robot cannot learn",
            call=f"the q6 experiment called your {call}",
            hint="return weights + alpha * delta * G[:, None] * activity[None, :] (check q5)",
        )
        return step

    return {
        "gabor_kernel": gabor_kernel,
        "gabor_amplitudes": gabor_amplitudes,
        "should_recruit": should_recruit,
        "ring_update": ring_update,
    }


# ---------------------------------------------------------------- the experiment and the verdict (checker)

CONDITIONS = {"ring": lambda config: config, "no_ring": lambda config: ablation(config, "no_ring")}


def learning_check(
    gabor_kernel: Callable | None = None,
    gabor_amplitudes: Callable | None = None,
    should_recruit: Callable | None = None,
    ring_update: Callable | None = None,
    seeds=LEARNING_SEEDS,
    *,
    config: NavigationConfig = LEARNING_CONFIG,
    conditions=tuple(CONDITIONS),
    into: dict | None = None,
    progress: bool = False,
) -> dict:
    """Escape latencies (per condition, per seed, per trial) with the given functions (None: the library's;
    q6 gives :func:`wired_functions`).

    Returns {"seeds", "latencies": {"ring": [[...], ...], "no_ring": ...}, "shortest": {...},
    "n_cells": {...}, "seconds"}: plain lists and numbers. ``conditions``: which of :data:`CONDITIONS` to run;
    ``into``: an earlier result (same seeds) that the new conditions are added to.
    """
    given = {
        "gabor_kernel": gabor_kernel,
        "gabor_amplitudes": gabor_amplitudes,
        "should_recruit": should_recruit,
        "ring_update": ring_update,
    }
    functions = {name: fn for name, fn in given.items() if fn is not None}
    out = into or {"seeds": [int(s) for s in seeds], "latencies": {}, "shortest": {}, "n_cells": {}, "seconds": 0.0}
    start = time.perf_counter()
    for label in conditions:
        runs = [
            run_experiment(CONDITIONS[label](config), int(seed), progress=progress, functions=functions)
            for seed in seeds
        ]
        out["latencies"][label] = [[int(x) for x in r.latencies] for r in runs]
        out["shortest"][label] = [[int(x) for x in r.shortest] for r in runs]
        out["n_cells"][label] = [int(r.n_cells) for r in runs]
    out["seconds"] += time.perf_counter() - start
    return out


def fall_ratios(latencies, early: int = EARLY, late: int = LATE) -> np.ndarray:
    """Per seed: mean latency of the first ``early`` trials / mean of the last ``late``."""
    latencies = np.asarray(latencies, dtype=float)
    return latencies[:, :early].mean(axis=1) / np.maximum(latencies[:, -late:].mean(axis=1), 1.0)


def verdict(result: dict, factor: float = FACTOR) -> tuple[bool, bool | None, str]:
    """(latency falls by ``factor``, ring total < no-ring total over all seeds (None: no-ring not run), a one-line
    summary of the numbers)."""
    ratios = fall_ratios(result["latencies"]["ring"])
    ratio = float(np.median(ratios))
    ring = np.sum(result["latencies"]["ring"], axis=1)
    summary = (
        f"with the ring, first {EARLY} / last {LATE} trials' mean latency = {ratio:.2f} (median of seeds; per "
        f"seed {', '.join(f'{r:.1f}' for r in ratios)}); total latency per seed with the ring "
        f"{', '.join(map(str, ring))} ({ring.sum()} in all)"
    )
    ok_ring = None
    if "no_ring" in result["latencies"]:
        no_ring = np.sum(result["latencies"]["no_ring"], axis=1)
        summary += f", without {', '.join(map(str, no_ring))} ({no_ring.sum()} in all)"
        ok_ring = bool(ring.sum() < no_ring.sum())
    summary += f" steps; {np.mean(result['n_cells']['ring']):.0f} view cells on average"
    return ratio >= factor, ok_ring, summary


def measure_reference(seeds=LEARNING_SEEDS, progress: bool = False) -> dict:
    """:func:`learning_check` with the library's own pieces and the verdict: how the thresholds were set."""
    result = learning_check(seeds=seeds, progress=progress)
    ok_fall, ok_ring, summary = verdict(result)
    return {**result, "passed": ok_fall and ok_ring, "summary": summary}
