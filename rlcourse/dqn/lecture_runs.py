"""The training runs lecture 04 shows, computed once from their seeds and shipped in :data:`SHIPPED`.

The lecture's ablations (3 variants × 3 seeds × 10 000 steps), its double-DQN runs and the shipped
configuration's run to the solved threshold take about two minutes of one core, too slow for a lecture that
must execute in a minute. ``python -m rlcourse.dqn.lecture_runs`` trains them (:func:`compute`) and writes the
file; :func:`load` gives them back as :class:`TrainResult`\\ s (without networks) for the plots. Every run is
seeded through :func:`train_dqn`, so regenerating gives the same numbers (a test retrains one run and compares).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from rlcourse.dqn.train import DQNConfig, TrainResult, ablation_configs, train_dqn

SHIPPED = Path(__file__).resolve().parents[2] / "data" / "dqn" / "lecture_runs.npz"
SHORT = DQNConfig(total_steps=10_000, n_fixed_states=200)  # the ablations' budget (the shipped one: 50 000)
SEEDS = (0, 1, 2)
_ARRAYS = (
    "episode_returns",
    "episode_end_steps",
    "loss_steps",
    "losses",
    "q_steps",
    "mean_max_q",
    "eval_steps",
    "eval_returns",
)


def specs() -> dict[str, tuple[DQNConfig, tuple[int, ...], dict]]:
    """{group: (config, seeds, keyword arguments of train_dqn)}: what lecture 04 shows."""
    groups = {
        name: (config, SEEDS, dict(eval_every=1_000, eval_episodes=20))
        for name, config in ablation_configs(SHORT).items()
    }
    groups["double DQN"] = (SHORT.with_(double=True), SEEDS, dict(eval_every=SHORT.total_steps, eval_episodes=20))
    groups["shipped DQN"] = (DQNConfig(), (0,), dict(eval_every=1_000, eval_episodes=100, stop_when_solved=True))
    return groups


def compute(progress: bool = False) -> dict[str, list[TrainResult]]:
    """Train every run of :func:`specs`, with one torch thread (as the shipped file was made)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return {
            name: [train_dqn(config, seed, progress=progress, **kwargs) for seed in seeds]
            for name, (config, seeds, kwargs) in specs().items()
        }
    finally:
        torch.set_num_threads(threads)


def save(runs: dict[str, list[TrainResult]], path: Path = SHIPPED) -> None:
    arrays, index = {}, {}
    for name, results in runs.items():
        index[name] = [
            {
                "seed": r.seed,
                "config": asdict(r.config),
                "solved_step": r.solved_step,
                "train_seconds": r.train_seconds,
                "eval_seconds": r.eval_seconds,
            }
            for r in results
        ]
        for k, r in enumerate(results):
            arrays.update({f"{name}/{k}/{field}": getattr(r, field) for field in _ARRAYS})
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, index=json.dumps(index), **arrays)


def load(path: Path = SHIPPED) -> dict[str, list[TrainResult]]:
    """The shipped runs: {group: [TrainResult per seed]}, ``q_net`` None."""
    with np.load(path) as data:
        index = json.loads(str(data["index"]))
        runs = {}
        for name, entries in index.items():
            runs[name] = []
            for k, e in enumerate(entries):
                config = DQNConfig(**{**e["config"], "hidden": tuple(e["config"]["hidden"])})
                runs[name].append(
                    TrainResult(
                        config,
                        e["seed"],
                        *(data[f"{name}/{k}/{field}"] for field in _ARRAYS),
                        e["solved_step"],
                        e["train_seconds"],
                        e["eval_seconds"],
                    )
                )
    return runs


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="train lecture 04's runs and write them to a file")
    parser.add_argument("--out", type=Path, default=SHIPPED)
    args = parser.parse_args(argv)
    save(compute(progress=True), args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
