"""Lecture 07's shipped data and figures: data/car_racing/results.npz holds the runs that `rlcourse bench car_racing`
measured (data/bench/car_racing.json), `python -m rlcourse.car_racing.results --quick` writes an archive that
load_results reads back, the pixel DQN's training log is read back from what `rlcourse train car-racing` writes, and
the lecture's plots return Figures that pyplot does not hold."""

from __future__ import annotations

import json

import matplotlib.pyplot as plt
import numpy as np
import pytest
from conftest import ROOT

from rlcourse.car_racing import plots, results
from rlcourse.car_racing.pixel_dqn import PixelDQNConfig, PixelDQNResult, write_training_log


def _bench() -> dict[str, float]:
    data = json.loads((ROOT / "data" / "bench" / "car_racing.json").read_text())
    return {f["name"]: f["value"] for f in data["figures"]}


def test_shipped_results_are_the_benchmarked_runs():
    shipped, bench = results.load_results(), _bench()
    assert list(shipped.seeds) == [0, 1, 2, 3, 4]
    assert shipped.eval_returns.shape == (5, len(shipped.eval_steps)) and shipped.eval_steps[-1] == 20_000
    assert shipped.episode_returns.shape == (5, len(shipped.episode_end_steps))
    for seed, final in zip(shipped.seeds, shipped.eval_returns[:, -1]):
        name = f"Pendulum-v1 DDPG seed {seed}: return of μ at 20,000 steps (10 episodes)"
        assert final == pytest.approx(bench[name])
    assert shipped.best_fitness.shape == shipped.mean_fitness.shape == (5, 30)
    for seed, best in zip(shipped.seeds, shipped.best_fitness):
        name = f"CartPole-v1 GA seed {seed}: first generation whose fittest scores 500 (of 30)"
        solved = np.flatnonzero(best >= 500.0)
        assert (solved[0] + 1 if len(solved) else np.nan) == pytest.approx(bench[name], nan_ok=True)


@pytest.mark.slow
def test_results_command_writes_an_archive_that_loads(tmp_path, one_torch_thread):
    path = tmp_path / "results.npz"
    assert results.main(["--quick", "--no-progress", "--out", str(path)]) == 0
    loaded = results.load_results(path)
    assert list(loaded.seeds) == [0, 1]
    assert loaded.eval_returns.shape == (2, 3) and list(loaded.eval_steps) == [1_000, 2_000, 3_000]
    assert loaded.best_fitness.shape == (2, 5) and loaded.ga_population == 12
    assert np.all(loaded.best_fitness >= loaded.mean_fitness)


def _fake_log(tmp_path, steps: int = 20_000):
    rng = np.random.default_rng(0)
    ends = np.arange(200, steps + 1, 200)
    result = PixelDQNResult(
        PixelDQNConfig(), 0, rng.normal(-30, 10, len(ends)), ends, np.arange(1_000, steps + 1, 1_000),
        rng.random(steps // 1_000), steps, 123.0,
    )  # fmt: skip
    path = tmp_path / "training_seed0.md"
    write_training_log(path, result, "rlcourse train car-racing --seed 0", "an env", 4)
    return path, result


def test_training_log_reads_back_what_train_writes(tmp_path):
    assert results.read_training_log(tmp_path / "missing.md") is None  # the run has not finished a stage
    path, result = _fake_log(tmp_path)
    half = tmp_path / "half.md"
    half.write_text(path.read_text()[:300])  # caught while the run rewrites it
    assert results.read_training_log(half) is None
    log = results.read_training_log(path)
    assert log.header["agent steps"].startswith("20,000")
    assert list(log.step_ends) == list(np.linspace(0, 20_000, 11)[1:])
    assert log.episodes.sum() == len(result.episode_returns)
    first = result.episode_end_steps <= 2_000
    assert log.mean_return[0] == pytest.approx(result.episode_returns[first].mean(), abs=0.05)


def test_soft_and_hard_target_updates_follow_their_rules():
    online = np.linspace(0.0, 1.0, 50)
    tracked = plots.track_targets(online, tau=0.1, period=10)
    assert tracked["hard"][10] == pytest.approx(online[10]) and tracked["hard"][19] == pytest.approx(online[10])
    expected = online[0]
    for w in online:
        expected = 0.9 * expected + 0.1 * w
    assert tracked["soft"][-1] == pytest.approx(expected, rel=1e-5)


def test_dropout_comparison_prints_the_report_tables():
    text = plots.format_dropout_comparison()
    for cell in ("849.99 ± 78.72", "894.38 ± 24.50", "906.67 ± 23.60", "892.62 ± 41.48"):
        assert cell in text
    assert "901.00 ± 10.00" in plots.format_dropout_comparison({"random tracks": (901.0, 10.0)})


def test_lecture_plots_return_figures_pyplot_does_not_hold(tmp_path):
    before = plt.get_fignums()
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 256, (96, 96, 3), dtype=np.uint8)
    assert len([ax for ax in plots.plot_preprocessing(frame).axes if ax.get_visible()]) == 6 + 1  # + colour bar
    assert len(plots.plot_grass_detection({"a": frame, "b": frame}).axes) == 4
    assert len(plots.plot_renderer_comparison(frame, frame).axes) == 3 + 1
    assert len(plots.plot_dropout_tables().axes) == 1
    assert len(plots.plot_target_updates(np.linspace(0, 1, 30), 0.1, 10).axes) == 1
    runs = results.AgentRuns(
        seeds=np.arange(2), eval_steps=np.array([1_000, 2_000]), eval_returns=rng.normal(-500, 100, (2, 2)),
        eval_episodes=10, episode_end_steps=np.array([200, 400, 600]), episode_returns=rng.normal(-900, 50, (2, 3)),
        ddpg_cpu_seconds=np.ones(2), best_fitness=np.array([[20.0, 500.0], [30.0, 200.0]]),
        mean_fitness=np.full((2, 2), 15.0), ga_cpu_seconds=np.ones(2), ga_population=12, ga_episodes=5,
    )  # fmt: skip
    assert len(plots.plot_ddpg_curves(runs).axes) == 2
    assert len(plots.plot_ga_curves(runs).axes) == 1
    path, _ = _fake_log(tmp_path)
    assert len(plots.plot_training_log(results.read_training_log(path)).axes) == 2
    assert plt.get_fignums() == before
