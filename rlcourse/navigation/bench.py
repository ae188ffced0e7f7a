"""Benchmark of the place-cell robot (lecture example 2): speed and learning.

Speed: environment steps per second with the camera rendering and the 9 000 Gabor responses; the
wall-clock time of one seed's 20-trial experiment with the library's fast paths. (With the five ex6
functions passed as Python functions, ``run_experiment(functions=...)``, one best_rotation call per
view cell and step makes the full-size run take minutes; not timed here.)
Learning (full run only), with and without the ring:

* empty arena: after the 20 trials, the robot's own policy as the trials left it (softmax at its last β,
  weights frozen) from 10 random starts: Σ latency / Σ shortest path per seed, median over seeds, on
  seeds 0–9 (the issue's 10 seeds) and on seeds 10–19 — and, on seeds 0–9, the same when the robot goes
  on learning in those 10 trials;
* the trial from which three consecutive trials take ≤ 1.5 × their shortest paths, with and without
  ring generalisation (median over seeds), on the same seed sets;
* both again on 20 seeds that were not used to choose the defaults (seeds 20–39);
* on seeds 0–9, both for the lecture's other ablations too (no alignment, few filters): lecture 06 plots these
  runs, shipped in ``data/navigation/seed_runs.json`` (``rlcourse.navigation.seed_runs``);
* the same latency ratio in the obstacle and office layouts (5 seeds each);
* ex6 q6's learning check with the reference pieces: the figures its thresholds stand on (the exercise quotes them).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from rlcourse.bench import Figure
from rlcourse.navigation import action_cells, gabor, seed_runs, view_cells
from rlcourse.navigation import check as nc
from rlcourse.navigation import experiment as ne
from rlcourse.navigation.env import PlaceCellArenaEnv

SEEDS = seed_runs.SEEDS
# The defaults were chosen on seeds 0-19 (sweeps over beta, alpha, gamma, SARSA vs Q); seeds 20-39 only checked the
# chosen setting, they never compared settings.
SEED_SETS = ((SEEDS, "seeds 0-9"), (range(10, 20), "seeds 10-19"), (range(20, 40), "seeds 20-39, held out"))
LAYOUT_SEEDS = range(5)
REFERENCES = {
    "gabor_kernel": gabor.gabor_kernel,
    "gabor_amplitudes": gabor.gabor_amplitudes,
    "best_rotation": view_cells.best_rotation,
    "should_recruit": view_cells.should_recruit,
    "ring_update": action_cells.ring_update,
}  # run_experiment(functions=REFERENCES): the ex6 path


def env_steps_per_second(n_steps: int) -> float:
    env = PlaceCellArenaEnv("empty", observation="gabor")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 120, size=n_steps)
    start = time.perf_counter()
    for action in actions:
        if env.step(int(action))[2]:
            env.reset()
    return n_steps / (time.perf_counter() - start)


def _seconds(config: ne.NavigationConfig, functions=None) -> float:
    """Wall clock of one seed's experiment."""
    start = time.perf_counter()
    ne.run_experiment(config, seed=0, functions=functions)
    return time.perf_counter() - start


def _learning_check() -> list[Figure]:
    reference = nc.measure_reference()
    ratios = nc.fall_ratios(reference["latencies"]["ring"])
    ring, none = (np.sum(reference["latencies"][c], axis=1) for c in ("ring", "no_ring"))
    where = f"seeds {', '.join(map(str, reference['seeds']))}"
    return [
        Figure(
            f"ex6 q6 learning check, reference pieces: first {nc.EARLY} / last {nc.LATE} trials' latency, median "
            f"over {where}, with the ring",
            float(np.median(ratios)),
            "x",
            f">= {nc.FACTOR:g}",
            f"per seed {', '.join(f'{r:.1f}' for r in ratios)}",
            bool(np.median(ratios) >= nc.FACTOR),
        ),
        Figure(
            f"ex6 q6 learning check, reference pieces: total latency with the ring ({where})",
            float(ring.sum()),
            "steps",
            "< without the ring",
            f"per seed {', '.join(map(str, ring))}",
            bool(ring.sum() < none.sum()),
        ),
        Figure(
            f"ex6 q6 learning check, reference pieces: total latency without the ring ({where})",
            float(none.sum()),
            "steps",
            "",
            f"per seed {', '.join(map(str, none))}",
        ),
        Figure(
            "ex6 q6 learning check, reference pieces, in one process: time",
            reference["seconds"],
            "s",
            "",
            "the limit is course.toml's; `rlcourse bench grading` times the jailed check",
        ),
    ]


def run(quick: bool = False) -> list[Figure]:
    config = ne.NavigationConfig()
    if quick:
        config = replace(config, n_trials=2, exploration_steps=50, max_trial_steps=30)
    steps = env_steps_per_second(300 if quick else 3000)
    figures = [
        Figure(
            "environment steps/s (camera + 9000 Gabor responses, 1 process)",
            steps,
            "steps/s",
            ">= 1000",
            "issue 7 speed goal",
            None if quick else steps >= 1000,
        )
    ]
    elapsed = _seconds(config)
    figures.append(
        Figure(
            f"one seed's {config.n_trials}-trial experiment (with exploration)",
            elapsed,
            "s",
            "<= 60",
            "issue 7 speed goal",
            None if quick else elapsed <= 60,
        )
    )
    if quick:
        return figures
    for seeds, name in SEED_SETS:
        # seeds 0-9 also run the lecture's other ablations: lecture 06 plots these very runs (seed_runs.SHIPPED)
        runs = seed_runs.run_conditions(config, seeds, ne.ABLATIONS if seeds is SEEDS else ("full", "no_ring"))
        ring, none = runs["full"], runs["no_ring"]
        where = f"median of {len(seeds)} seeds, {name}"
        ratio = seed_runs.median(ring, "policy_ratio")
        figures.append(
            Figure(
                f"escape latency after 20 trials / shortest path (learned policy, 10 starts per seed; {where})",
                ratio,
                "x",
                "<= 1.5",
                "Stroesslin et al. 2005: navigation map after ~20 trials",
                ratio <= 1.5,
            )
        )
        if seeds is SEEDS:
            figures.append(
                Figure(
                    f"the same while it goes on learning in those 10 trials ({where})",
                    seed_runs.median(ring, "learning_ratio"),
                    "x",
                    "",
                    "for comparison",
                )
            )
        with_ring, without = (seed_runs.median(r, "trials_to_criterion") for r in (ring, none))
        figures.append(
            Figure(
                f"trials until 3 trials take <= 1.5 x shortest, with ring generalisation ({where})",
                with_ring,
                "trials",
                "< without ring",
                "lecture: neighbouring actions learn too",
                with_ring < without,
            )
        )
        figures.append(
            Figure(
                f"trials until 3 trials take <= 1.5 x shortest, without ring generalisation ({where})",
                without,
                "trials",
                "",
                "ablation",
            )
        )
        for ablation in (name for name in runs if name not in ("full", "no_ring")):
            figures.append(
                Figure(
                    f"escape latency after 20 trials / shortest path, {ablation} ({where})",
                    seed_runs.median(runs[ablation], "policy_ratio"),
                    "x",
                    "",
                    "ablation",
                )
            )
            figures.append(
                Figure(
                    f"trials until 3 trials take <= 1.5 x shortest, {ablation} ({where})",
                    seed_runs.median(runs[ablation], "trials_to_criterion"),
                    "trials",
                    "",
                    "ablation",
                )
            )
    for layout in ("obstacle", "office"):
        results = seed_runs.run_conditions(replace(config, layout=layout), LAYOUT_SEEDS, ("full",))["full"]
        figures.append(
            Figure(
                f"escape latency after 20 trials / shortest path, {layout} layout (median of 5 seeds)",
                seed_runs.median(results, "policy_ratio"),
                "x",
                "",
                "lecture: office environment (Sheynikhovich et al. 2009)",
            )
        )
    return figures + _learning_check()
