"""Lecture 08's shipped data and figures: data/arm/section51.npz is the run that `rlcourse bench arm` measured
(data/bench/arm.json), `python -m rlcourse.arm.results` writes an archive that load_section_51 reads back, and the
plots the lecture adds return Figures that pyplot does not hold (nothing is shown twice in a notebook)."""

from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
import pytest
from conftest import ROOT

from rlcourse.arm import model, results
from rlcourse.arm import plots as armplots


def _bench(name: str) -> dict[str, float]:
    data = json.loads((ROOT / "data" / "bench" / f"{name}.json").read_text())
    return {f["name"]: f["value"] for f in data["figures"]}


def test_shipped_section_51_is_the_benchmarked_run():
    shipped, bench = results.load_section_51(), _bench("arm")
    assert shipped.vision_error == pytest.approx(bench["vision pre-training: target estimate error on held-out images"])
    for kind in results.SECTION_51_KINDS:
        for split, n in (("train", 6), ("test", 4)):
            distance = shipped.distance[kind][split]
            assert distance.shape == (n,) and shipped.states[kind][split].shape == (n, model.HORIZON, 6)
            assert distance.mean() == pytest.approx(bench[f"5.1 {kind}: final distance, {n} {split} conditions"])
        assert shipped.policy_costs[kind].shape == (4,)  # the thesis's 4 MDGPS iterations
    assert min(shipped.policy_costs["img"]) == pytest.approx(
        bench["5.2 tgt, 2 layers: lowest policy cost on the train conditions"]
    )
    assert shipped.estimates["test"].shape == (4, model.HORIZON, 2)


def test_committed_figures_reads_the_benchmark_output():
    figures = results.committed_figures("arm")
    assert figures["5.1 whole experiment"]["unit"] == "s"


def test_shipped_vision_network_sees_the_targets():
    from rlcourse.arm import policies

    net = results.load_section_51().net()
    chosen = model.conditions("train")
    angles, targets = np.array([c.angles for c in chosen]), np.array([c.target for c in chosen])
    seen = policies.vision_inputs(net, angles, targets)
    assert seen["fp"].shape == (6, 2 * policies.N_FEATURES)
    assert np.linalg.norm(seen["img"] - targets, axis=1).mean() < 5.0  # the two targets are 10 apart


@pytest.mark.slow
def test_results_command_writes_an_archive_that_loads(tmp_path):
    path = tmp_path / "section51.npz"
    assert results.main(["--quick", "--out", str(path)]) == 0
    loaded = results.load_section_51(path)
    assert set(loaded.distance) == set(results.SECTION_51_KINDS)
    assert loaded.lqr_costs.shape[0] == 6 and loaded.net() is not None


def test_lecture_plots_return_figures_pyplot_does_not_hold():
    from rlcourse.apprenticeship import irl, maxent
    from rlcourse.apprenticeship import plots as aplots

    before = plt.get_fignums()
    conditions = model.conditions("test")
    X = np.stack([np.tile(model.initial_state(c.angles), (model.HORIZON, 1)) for c in conditions])
    assert len(armplots.plot_ilqr([3.0, 2.0], X[:2], conditions[0]).axes) == 2
    images = np.zeros((2, 64, 64, 3), np.uint8)
    assert len(armplots.plot_feature_points(images, np.zeros((2, 10, 2)), ["a", "b"]).axes) == 2
    distances = {k: {"train": np.ones(6), "test": np.ones(4)} for k in ("tgt", "img")}
    assert len(armplots.plot_final_distances(distances).axes) == 2
    assert len(armplots.plot_target_estimates(X, X[..., 4:6], conditions).axes) == 2
    assert len(armplots.plot_reaches({"tgt": X}, conditions).axes) == 1
    problem = irl.terrain_expert(6, n_demos=5, horizon=12, seed=0)
    policies_t = maxent.soft_value_iteration(problem.next_state, problem.features @ np.ones(6), 12)
    visits = maxent.state_visitation(problem.next_state, policies_t, irl.start_distribution(problem.demos, 36))
    assert len(aplots.plot_visitation(problem.terrain, problem.demos, visits, [2.0, 1.0]).axes) == 4  # + colour bar
    assert plt.get_fignums() == before
