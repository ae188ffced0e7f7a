"""A genetic algorithm over the weights of a small policy network: the continuous-actions thesis' neuroevolution.

Each individual is the flat weight vector θ of a policy a = argmax_a f_θ(s)_a on a feature vector s (an MLP with
tanh hidden units; the thesis feeds CarRacing's handcrafted features and discretises the actions). Its fitness is
its mean return over a few episodes, the same episodes (reset seeds) for the whole generation. A generation:

    keep the ``n_elite`` fittest unchanged (elitism);
    select the ``n_parents`` fittest (truncation selection, :func:`select_parents`);
    fill the rest with children: two parents drawn from them, uniform crossover with probability
    ``crossover_rate`` (else a copy of the first), then mutation of each weight with probability ``mutation_rate``.

The thesis: population 12, crossover 80 %, mutation 40 %, a mutated weight replaced by a draw in (−0.1, 0.1); one
parent network bred from the best two per generation. Here mutation adds N(0, σ²) to the weight (Such et al. 2018's
Gaussian mutation, which keeps what selection found) and several elites and parents are kept.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from rlcourse.bench import Figure


@dataclass(frozen=True)
class GAConfig:
    """Hyperparameters; the defaults solve CartPole-v1 (return 500) in a few generations on most seeds."""

    env_id: str = "CartPole-v1"
    hidden: int = 8  # tanh units of the policy's one hidden layer
    population: int = 12  # the thesis' population
    n_elite: int = 2  # copied unchanged into the next generation
    n_parents: int = 4  # the fittest that breed
    crossover_rate: float = 0.8  # the thesis' 80 %
    share: float = 0.5  # uniform crossover: the probability that a weight comes from the first parent
    mutation_rate: float = 0.4  # the thesis' 40 %: the probability that a weight is mutated
    mutation_scale: float = 0.5  # σ of the Gaussian added to a mutated weight
    init_scale: float = 1.0  # initial weights ~ N(0, init_scale²)
    generations: int = 30
    episodes: int = 5  # episodes per fitness evaluation

    def with_(self, **changes) -> GAConfig:
        return replace(self, **changes)


# --------------------------------------------------------------------------------------------
# The policy: a flat weight vector
# --------------------------------------------------------------------------------------------
def n_weights(obs_dim: int, hidden: int, n_actions: int) -> int:
    """|θ| of the MLP obs_dim → hidden (tanh) → n_actions: W1, b1, W2, b2."""
    return hidden * obs_dim + hidden + n_actions * hidden + n_actions


def policy_actions(theta: np.ndarray, obs: np.ndarray, hidden: int, n_actions: int) -> np.ndarray:
    """a_n = argmax_a (W2 tanh(W1 s_n + b1) + b2)_a with each row n of ``obs`` acted on by its own θ_n.

    ``theta``: (n, |θ|), ``obs``: (n, obs_dim); one batched product for a whole population's episodes.
    """
    n, obs_dim = obs.shape
    sizes = np.cumsum([hidden * obs_dim, hidden, n_actions * hidden])
    w1, b1, w2, b2 = np.split(theta, sizes, axis=1)
    h = np.tanh(np.einsum("nhd,nd->nh", w1.reshape(n, hidden, obs_dim), obs) + b1)
    return np.argmax(np.einsum("nah,nh->na", w2.reshape(n, n_actions, hidden), h) + b2, axis=1)


def evaluate_population(population: np.ndarray, config: GAConfig, seed: int) -> np.ndarray:
    """Fitness: each individual's mean return over ``config.episodes`` episodes, all run side by side; episode j
    of every individual resets with the same seed (seed + j), so individuals are compared on the same starts."""
    n = len(population) * config.episodes
    envs = gym.make_vec(config.env_id, num_envs=n, vectorization_mode="sync")  # sync: a reset seed per episode
    n_actions = int(envs.single_action_space.n)
    obs, _ = envs.reset(seed=[seed + j for _ in population for j in range(config.episodes)])
    theta = np.repeat(population, config.episodes, axis=0)
    returns, alive = np.zeros(n), np.ones(n, dtype=bool)
    while alive.any():
        obs, reward, terminated, truncated, _ = envs.step(policy_actions(theta, obs, config.hidden, n_actions))
        returns += reward * alive
        alive &= ~(terminated | truncated)
    envs.close()
    return returns.reshape(len(population), config.episodes).mean(axis=1)


# --------------------------------------------------------------------------------------------
# Variation and selection (ex7 answers)
# --------------------------------------------------------------------------------------------
def select_parents(fitness: np.ndarray, n_parents: int) -> np.ndarray:
    """Truncation selection: the indices of the ``n_parents`` fittest individuals, fittest first (ties: the lower
    index first, so selection itself is deterministic)."""
    return np.argsort(-np.asarray(fitness), kind="stable")[:n_parents]


def elites(population: np.ndarray, fitness: np.ndarray, n_elite: int) -> np.ndarray:
    """Elitism: copies of the ``n_elite`` fittest individuals (rows of ``population``), fittest first, unchanged;
    the order of :func:`select_parents` (ties: the lower index first)."""
    return np.array(population[select_parents(fitness, n_elite)], copy=True)


def uniform_crossover(first: np.ndarray, second: np.ndarray, share: float, rng: np.random.Generator) -> np.ndarray:
    """child_i = first_i with probability ``share``, else second_i, independently for every weight i."""
    return np.where(rng.random(first.shape) < share, first, second)


def mutate(theta: np.ndarray, rate: float, scale: float, rng: np.random.Generator) -> np.ndarray:
    """θ_i + σ ε_i, ε_i ~ N(0, 1), for each weight i with probability ``rate``; the others unchanged."""
    return theta + (rng.random(theta.shape) < rate) * scale * rng.standard_normal(theta.shape)


def next_generation(population: np.ndarray, fitness: np.ndarray, config: GAConfig, rng: np.random.Generator):
    """The elites unchanged (fittest first), then children of parents from :func:`select_parents`."""
    order = select_parents(fitness, max(config.n_elite, config.n_parents))
    parents = population[order[: config.n_parents]]
    children = []
    for _ in range(len(population) - config.n_elite):
        i, j = rng.choice(len(parents), size=2, replace=False)
        child = parents[i]
        if rng.random() < config.crossover_rate:
            child = uniform_crossover(parents[i], parents[j], config.share, rng)
        children.append(mutate(child, config.mutation_rate, config.mutation_scale, rng))
    return np.concatenate([population[order[: config.n_elite]], np.asarray(children)])


# --------------------------------------------------------------------------------------------
# The loop
# --------------------------------------------------------------------------------------------
@dataclass
class GAResult:
    config: GAConfig
    seed: int
    best_fitness: np.ndarray  # per generation, the fittest individual's fitness
    mean_fitness: np.ndarray  # per generation, the population's mean fitness
    best_theta: np.ndarray  # the fittest individual of the last evaluated generation
    cpu_seconds: float


def train_genetic(config: GAConfig = GAConfig(), seed: int = 0, *, progress: bool = True) -> GAResult:
    """Evolve ``config.generations`` generations from a N(0, init_scale²) population; seeded by ``seed`` alone
    (the initial weights, the variation and every generation's episode seeds)."""
    cfg = config
    rng = np.random.default_rng(seed)
    env = gym.make(cfg.env_id)
    size = n_weights(env.observation_space.shape[0], cfg.hidden, int(env.action_space.n))
    env.close()
    population = cfg.init_scale * rng.standard_normal((cfg.population, size))
    best, mean = [], []
    start = time.process_time()
    for _ in tqdm(range(cfg.generations), disable=not progress, desc=f"GA seed {seed}", leave=False):
        fitness = evaluate_population(population, cfg, seed=int(rng.integers(2**31)))
        best.append(fitness.max())
        mean.append(fitness.mean())
        best_theta = population[select_parents(fitness, 1)[0]]
        population = next_generation(population, fitness, cfg, rng)
    return GAResult(cfg, seed, np.asarray(best), np.asarray(mean), best_theta, time.process_time() - start)


# --------------------------------------------------------------------------------------------
# Benchmark
# --------------------------------------------------------------------------------------------
def genetic_cartpole_figures(quick: bool = False) -> list[Figure]:
    """CartPole-v1, 5 seeds × 30 generations of 12 (quick: 2 seeds × 5): the generation in which the fittest first
    scores 500 per seed, the last generation's fittest on 20 new episodes, and CPU time."""
    config = GAConfig(generations=5) if quick else GAConfig()
    seeds = range(2) if quick else range(5)
    results = [train_genetic(config, seed, progress=False) for seed in seeds]
    test = config.with_(episodes=20)
    figures = []
    for r in results:
        solved = np.flatnonzero(r.best_fitness >= 500.0)
        figures.append(
            Figure(
                f"CartPole-v1 GA seed {r.seed}: first generation whose fittest scores 500 (of {config.generations})",
                float(solved[0] + 1) if len(solved) else float("nan"),
                goal=f"<= {config.generations}" if not quick else "",
                reference="thesis: population 12, 150 generations on CarRacing features",
                ok=bool(len(solved)) if not quick else None,
            )
        )
        held_out = float(evaluate_population(r.best_theta[None], test, seed=123)[0])
        figures.append(
            Figure(
                f"CartPole-v1 GA seed {r.seed}: the last generation's fittest, mean return on 20 new episodes",
                held_out,
                goal=">= 475" if not quick else "",
                reference="CartPole-v1 solved: 475",
                ok=held_out >= 475 if not quick else None,
            )
        )
    figures.append(
        Figure(
            f"CartPole-v1 GA: CPU time per run of {config.generations} generations (mean of seeds)",
            float(np.mean([r.cpu_seconds for r in results])),
            "s",
        )
    )
    return figures
