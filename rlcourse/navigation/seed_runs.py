"""The navigation benchmark's per-seed runs, kept as data so that lecture 06 shows the benchmark's seeds.

One seed's 20-trial experiment takes about 10 s, so the 40 runs behind the lecture's ablation figure (4
conditions × seeds 0–9) do not fit into a lecture that must execute in a minute. ``python -m
rlcourse.navigation.seed_runs`` computes them from the seeds and writes :data:`SHIPPED`; every run is seeded,
so the file comes out the same each time. ``rlcourse bench navigation`` computes its figures with
:func:`run_conditions` too, so the file's medians of seeds 0–9 are the benchmark's figures (a test checks it).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from rlcourse.navigation import experiment as ne

SHIPPED = Path(__file__).resolve().parents[2] / "data" / "navigation" / "seed_runs.json"
SEEDS = range(10)


@dataclass(frozen=True)
class SeedRun:
    """What the benchmark keeps of one seed's experiment (``latencies``/``shortest``: what the plots read)."""

    seed: int
    latencies: np.ndarray  # (n_trials,) escape latency of each trial
    shortest: np.ndarray  # (n_trials,) shortest path from each trial's start
    policy_ratio: float  # latency_ratio(learn=False): the learned policy, weights frozen
    learning_ratio: float  # latency_ratio(learn=True): going on learning
    trials_to_criterion: float  # inf if never


def summarise(result: ne.NavigationResult) -> SeedRun:
    return SeedRun(
        result.seed,
        result.latencies,
        result.shortest,
        ne.latency_ratio(result, learn=False),
        ne.latency_ratio(result, learn=True),
        ne.trials_to_criterion(result),
    )


def run_conditions(
    config: ne.NavigationConfig, seeds, names=ne.ABLATIONS, progress: bool = False
) -> dict[str, list[SeedRun]]:
    """{ablation name: [SeedRun per seed]} for the ablations ``names`` of ``config`` (see :func:`ne.ablation`)."""
    jobs = [(name, int(s)) for name in names for s in seeds]
    runs: dict[str, list[SeedRun]] = {name: [] for name in names}
    for name, seed in tqdm(jobs, desc="navigation runs", disable=not progress):
        runs[name].append(summarise(ne.run_experiment(ne.ablation(config, name), seed)))
    return runs


def median(runs: list[SeedRun], field: str) -> float:
    return float(np.median([getattr(r, field) for r in runs]))


def _plain(run: SeedRun) -> dict:
    data = asdict(run)
    data["latencies"], data["shortest"] = run.latencies.tolist(), run.shortest.tolist()
    data["trials_to_criterion"] = None if np.isinf(run.trials_to_criterion) else run.trials_to_criterion
    return data


def save(config: ne.NavigationConfig, runs: dict[str, list[SeedRun]], path: Path = SHIPPED) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"config": asdict(config), "runs": {name: [_plain(r) for r in rs] for name, rs in runs.items()}}
    path.write_text(json.dumps(data, indent=1) + "\n")


def load(path: Path = SHIPPED) -> tuple[ne.NavigationConfig, dict[str, list[SeedRun]]]:
    data = json.loads(Path(path).read_text())

    def run(d: dict) -> SeedRun:
        ttc = d["trials_to_criterion"]
        return SeedRun(
            d["seed"],
            np.array(d["latencies"]),
            np.array(d["shortest"]),
            d["policy_ratio"],
            d["learning_ratio"],
            float("inf") if ttc is None else ttc,
        )

    return ne.NavigationConfig(**data["config"]), {name: [run(d) for d in rs] for name, rs in data["runs"].items()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=SHIPPED)
    args = parser.parse_args(argv)
    config = ne.NavigationConfig()
    save(config, run_conditions(config, SEEDS, progress=True), args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
