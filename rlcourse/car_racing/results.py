"""The agents' learning curves that lecture 07 loads instead of training (DDPG takes minutes; the lecture has seconds).

``python -m rlcourse.car_racing.results`` runs the two runs ``rlcourse bench car_racing`` measures, with the same
configurations and seeds: DDPG on Pendulum-v1 (:func:`rlcourse.car_racing.ddpg.ddpg_pendulum_figures`: 5 seeds ×
20 000 steps) and the genetic algorithm on CartPole-v1 (:func:`rlcourse.car_racing.genetic.genetic_cartpole_figures`:
5 seeds × 30 generations of 12), and writes ``data/car_racing/results.npz``: per DDPG seed the return of μ at every
evaluation and the training episodes' returns, per GA seed the fittest and the mean fitness of every generation,
and each run's CPU time. :func:`load_results` reads it back.

The shipped pixel DQN is not here: ``rlcourse train car-racing`` writes its own files (its net and its training
log, :func:`training_log_table` reads the log's learning curve).
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[2] / "data" / "car_racing"
RESULTS = DATA / "results.npz"
TRAINING_LOG = DATA / "training_seed0.md"

#: The DQN report's Tables 6.1–6.3: mean score and standard deviation over 100 random test tracks, per training
#: environment (1 fixed track, 3 fixed tracks, random tracks) and dropout rate after the second convolution. Table 6.3
#: has no 1-track row. The report's own numbers, not ours.
REPORT_DROPOUT_TABLES = {
    0.0: {"1 track": (849.99, 78.72), "3 tracks": (853.88, 127.71), "random tracks": (854.83, 107.14)},
    0.3: {"1 track": (894.38, 24.5), "3 tracks": (875.58, 43.58), "random tracks": (887.39, 24.65)},
    0.5: {"3 tracks": (906.67, 23.6), "random tracks": (892.62, 41.48)},
}


def agent_runs(quick: bool = False, progress: bool = True) -> dict[str, np.ndarray]:
    """Run DDPG on Pendulum and the GA on CartPole (the benchmark's configurations; ``quick``: its quick ones) and
    return the archive's entries (see :func:`load_results`)."""
    import torch

    from rlcourse.car_racing.ddpg import DDPGConfig, train_ddpg
    from rlcourse.car_racing.genetic import GAConfig, train_genetic

    torch.set_num_threads(1)  # the benchmark's runs, bit for bit
    ddpg_config = DDPGConfig(total_steps=3_000, eval_every=1_000) if quick else DDPGConfig()
    ga_config = GAConfig(generations=5) if quick else GAConfig()
    seeds = range(2) if quick else range(5)
    ddpg = [train_ddpg(ddpg_config, seed, progress=progress) for seed in seeds]
    ga = [train_genetic(ga_config, seed, progress=progress) for seed in seeds]
    n_episodes = min(len(r.episode_returns) for r in ddpg)  # Pendulum's episodes all last 200 steps
    return {
        "seeds": np.array(list(seeds)),
        "ddpg/eval_steps": ddpg[0].eval_steps,
        "ddpg/eval_returns": np.stack([r.eval_returns for r in ddpg]),
        "ddpg/episode_end_steps": ddpg[0].episode_end_steps[:n_episodes],
        "ddpg/episode_returns": np.stack([r.episode_returns[:n_episodes] for r in ddpg]),
        "ddpg/cpu_seconds": np.array([r.cpu_seconds for r in ddpg]),
        "ddpg/eval_episodes": np.array(ddpg_config.eval_episodes),
        "ga/best_fitness": np.stack([r.best_fitness for r in ga]),
        "ga/mean_fitness": np.stack([r.mean_fitness for r in ga]),
        "ga/cpu_seconds": np.array([r.cpu_seconds for r in ga]),
        "ga/population": np.array(ga_config.population),
        "ga/episodes": np.array(ga_config.episodes),
    }


def save_results(path: Path = RESULTS, quick: bool = False, progress: bool = True) -> Path:
    """Run :func:`agent_runs` and write them to ``path`` (a compressed .npz)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **agent_runs(quick, progress))
    return path


@dataclass
class AgentRuns:
    """The shipped curves. DDPG: ``eval_returns`` (seeds, evaluations) the mean return of μ (no noise) over
    ``eval_episodes`` episodes at ``eval_steps``; ``episode_returns`` (seeds, episodes) the training episodes' returns
    (with exploration noise) ending at ``episode_end_steps``. GA: ``best_fitness``, ``mean_fitness`` (seeds,
    generations), the fitness being the mean return over ``ga_episodes`` episodes."""

    seeds: np.ndarray
    eval_steps: np.ndarray
    eval_returns: np.ndarray
    eval_episodes: int
    episode_end_steps: np.ndarray
    episode_returns: np.ndarray
    ddpg_cpu_seconds: np.ndarray
    best_fitness: np.ndarray
    mean_fitness: np.ndarray
    ga_cpu_seconds: np.ndarray
    ga_population: int
    ga_episodes: int


def load_results(path: Path = RESULTS) -> AgentRuns:
    """Read the archive written by :func:`save_results`."""
    with np.load(path) as data:
        d = {name: data[name] for name in data.files}
    return AgentRuns(
        seeds=d["seeds"],
        eval_steps=d["ddpg/eval_steps"],
        eval_returns=d["ddpg/eval_returns"],
        eval_episodes=int(d["ddpg/eval_episodes"]),
        episode_end_steps=d["ddpg/episode_end_steps"],
        episode_returns=d["ddpg/episode_returns"],
        ddpg_cpu_seconds=d["ddpg/cpu_seconds"],
        best_fitness=d["ga/best_fitness"],
        mean_fitness=d["ga/mean_fitness"],
        ga_cpu_seconds=d["ga/cpu_seconds"],
        ga_population=int(d["ga/population"]),
        ga_episodes=int(d["ga/episodes"]),
    )


@dataclass
class TrainingLog:
    """What ``rlcourse train car-racing`` wrote to its training log: the header's rows and the learning curve
    (per stretch of agent steps: its end, the episodes ended in it, their mean training return, the mean loss)."""

    header: dict[str, str]
    step_ends: np.ndarray
    episodes: np.ndarray
    mean_return: np.ndarray  # nan where no episode ended
    mean_loss: np.ndarray  # nan where no update was logged


def _number(text: str) -> float:
    text = text.strip().replace(",", "")
    return float("nan") if text in ("–", "-", "") else float(text)


def read_training_log(path: Path = TRAINING_LOG) -> TrainingLog | None:
    """The shipped pixel DQN's training log (:func:`rlcourse.car_racing.pixel_dqn.training_log`), or None while
    the run has not finished its first stage (no file yet, or a file without its learning curve: being written)."""
    path = Path(path)
    if not path.is_file():
        return None
    header, rows = {}, []
    for line in path.read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 2 and cells[0] and not set(cells[0]) <= set("-:"):
            header[cells[0]] = cells[1]
        elif len(cells) == 4 and re.fullmatch(r"[\d,]+–[\d,]+", cells[0]):
            rows.append((_number(cells[0].split("–")[1]), _number(cells[1]), _number(cells[2]), _number(cells[3])))
    if not rows or "agent steps" not in header:  # caught while the run rewrites it: as if not written yet
        return None
    table = np.array(rows, dtype=float).reshape(-1, 4)
    return TrainingLog(header, table[:, 0], table[:, 1].astype(int), table[:, 2], table[:, 3])


def committed_figures(benchmark: str = "car_racing") -> dict[str, dict]:
    """The committed output of ``rlcourse bench NAME --json`` (data/bench/NAME.json): each figure by its name."""
    import json

    path = DATA.parent / "bench" / f"{benchmark}.json"
    return {f["name"]: f for f in json.loads(path.read_text())["figures"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rlcourse.car_racing.results", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=RESULTS, help=f"the archive (default {RESULTS})")
    parser.add_argument("--quick", action="store_true", help="the benchmark's quick configuration (seconds)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    path = save_results(args.out, args.quick, progress=not args.no_progress)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
