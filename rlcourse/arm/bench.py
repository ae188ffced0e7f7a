"""Benchmark of the arm (``rlcourse bench arm``): the thesis's §5.1 and §5.2 beside its figures.

§5.1: mean final end-effector distance on the 4 held-out (and the 6 train) conditions for the tgt, img and blind
policies; goals: img ≤ 1.5 × tgt and img < blind on the held-out conditions, the whole §5.1 run (shared
pre-training + three MDGPS runs) ≤ 10 min. The thesis gives §5.1 as bar charts only: vision beats blind, and even tgt.
§5.2: the lowest policy cost on the train conditions during MDGPS for fp-1/2/3 and tgt-2 (= the img policy of
§5.1). The thesis's costs (463; 286 / 261 / 682) use its own cost weights, so only their order compares.
"""

from __future__ import annotations

import time

import numpy as np

from rlcourse.arm.experiment import QUICK, ArmExperimentConfig, shared_pretraining, train_policy
from rlcourse.bench import Figure

THESIS_COST = {("img", 2): 463, ("fp", 1): 286, ("fp", 2): 261, ("fp", 3): 682}


def run(quick: bool = False) -> list[Figure]:
    config = QUICK if quick else ArmExperimentConfig()
    start = time.perf_counter()
    shared = shared_pretraining(config)
    runs = {kind: train_policy(kind, (20, 20), shared, config) for kind in ("tgt", "img", "blind")}
    section_51 = time.perf_counter() - start
    test = {k: float(np.mean(r.test_distance)) for k, r in runs.items()}
    figures = [
        Figure("vision pre-training: target estimate error on held-out images", shared.vision_error, "units"),
        Figure(
            "pre-training (6 iLQR trajectories + vision net)",
            shared.seconds,
            "s",
            reference="thesis: 5 LQR iterations x 3 samples",
        ),
    ]
    for kind, run_ in runs.items():
        figures.append(
            Figure(f"5.1 {kind}: final distance, 6 train conditions", float(np.mean(run_.train_distance)), "units")
        )
        figures.append(
            Figure(
                f"5.1 {kind}: final distance, 4 test conditions",
                test[kind],
                "units",
                reference="thesis Fig. 5.4: img < tgt < blind (bars only)",
            )
        )
    figures += [
        Figure(
            "5.1 img / tgt final distance, test",
            test["img"] / test["tgt"],
            "x",
            "<= 1.5",
            ok=test["img"] <= 1.5 * test["tgt"],
        ),
        Figure(
            "5.1 img / blind final distance, test",
            test["img"] / test["blind"],
            "x",
            "< 1",
            ok=test["img"] < test["blind"],
        ),
        Figure("5.1 whole experiment", section_51, "s", "<= 600", ok=section_51 <= 600),
    ]
    network_runs = {("img", 2): runs["img"]}
    network_runs.update({("fp", n): train_policy("fp", (20,) * n, shared, config) for n in (1, 2, 3)})
    for (kind, n), run_ in network_runs.items():
        name = "tgt" if kind == "img" else "fp"
        figures.append(
            Figure(
                f"5.2 {name}, {n} layers: lowest policy cost on the train conditions",
                min(run_.result.policy_costs),
                "",
                reference=f"thesis {THESIS_COST[(kind, n)]} (its own cost weights)",
            )
        )
    return figures
