"""The navigation experiment of lecture example 2: explore, then trials from random starts to the goal.

    pixels → Gabor amplitudes F(t) → view cells φ_j = exp(−‖F(t) − F_j‖²/2σ²) (after the best rotation)
           → action cells Q(s, a) = Σ_j w_j(a) φ_j (120 directions on a ring) → SARSA(λ) / Q(λ)

Exploration: a persistent random walk (the direction drifts a few actions per step) during which
view cells are recruited whenever fewer than ``min_active`` cells respond above ``threshold``.
Trials: from a random free start until the goal is reached (or ``max_trial_steps``); the number of
steps is the trial's escape latency, compared with the shortest possible number of steps.

``functions`` (ex6): a dict that may hold a student's "gabor_kernel", "gabor_amplitudes",
"best_rotation", "should_recruit" and "ring_update"; each given one replaces the library's everywhere
in the run (bank kernels, responses, view matching, recruitment, the ring update of the traces), so
that with all five given no library version of them is called. Missing keys: the library's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from tqdm.auto import tqdm

from rlcourse.navigation.action_cells import ActionCells
from rlcourse.navigation.arena import N_ACTIONS, shortest_path_steps
from rlcourse.navigation.camera import Camera
from rlcourse.navigation.env import PlaceCellArenaEnv
from rlcourse.navigation.gabor import default_bank
from rlcourse.navigation.view_cells import ViewCells, normalize


@dataclass(frozen=True)
class NavigationConfig:
    layout: str = "empty"
    n_trials: int = 20
    exploration_steps: int = 600
    max_trial_steps: int = 400
    fov_deg: float = 360.0
    # Gabor bank (fewer filters: the ablation)
    n_locations: int = 45
    n_wavelengths: int = 10
    n_orientations: int = 20
    # view cells
    sigma: float = 0.15  # sharp enough that far cells are silent
    threshold: float = 0.2
    min_active: int = 10
    align: bool = True
    recruit_in_trials: bool = False  # the lecture recruits while exploring
    # action cells
    width: float = 3.0  # ring generalisation, in actions (0: none — the ablation)
    alpha: float = 0.5  # on φ/‖φ‖
    gamma: float = 0.9
    lam: float = 0.9
    # SARSA(λ) with softmax exploration whose β grows 10 → 100 over the trials (how it was chosen: data/navigation/
    # TUNING.md; what it reaches: `rlcourse bench navigation`)
    method: str = "sarsa"
    policy: str = "softmax"
    epsilon: float = 0.1
    epsilon_final: float | None = None  # ε decays geometrically to this over the trials (None: constant)
    width_final: float | None = None  # the ring width shrinks geometrically to this (None: constant)
    neighbours: float = 1.0  # κ: the ring neighbours learn at κ·G of the winner's rate (the winner at 1)
    trace: str = "replacing"  # e ← max(γλ e, G φ) (accumulating piles up along a straight run)
    beta: float = 10.0  # softmax inverse temperature, on Q of φ/‖φ‖
    beta_final: float | None = 100.0  # β grows geometrically to this over the trials (None: constant)
    step_reward: float = -0.02  # every step that does not reach the goal (goal: +1); < 0 drives exploration


@dataclass
class NavigationResult:
    config: NavigationConfig
    seed: int
    latencies: np.ndarray  # (n_trials,) steps to the goal (max_trial_steps if not reached)
    shortest: np.ndarray  # (n_trials,) fewest possible steps from each start
    reached: np.ndarray  # (n_trials,) bool
    trajectories: list[np.ndarray]  # positions (steps + 1, 2) of each trial
    exploration: np.ndarray  # positions of the exploration walk
    view_cells: ViewCells = field(repr=False)
    action_cells: ActionCells = field(repr=False)
    functions: dict = field(default_factory=dict, repr=False)  # the replaced functions (ex6), if any

    @property
    def n_cells(self) -> int:
        return self.view_cells.n_cells


FUNCTION_NAMES = ("gabor_kernel", "gabor_amplitudes", "best_rotation", "should_recruit", "ring_update")


def _functions(functions: dict[str, Callable] | None) -> dict[str, Callable]:
    """The replaced functions, checked against :data:`FUNCTION_NAMES`."""
    functions = dict(functions or {})
    unknown = set(functions) - set(FUNCTION_NAMES)
    if unknown:
        raise ValueError(f"unknown functions {sorted(unknown)}; expected some of {FUNCTION_NAMES}")
    return functions


def make_env(config: NavigationConfig, functions: dict[str, Callable] | None = None) -> PlaceCellArenaEnv:
    """The environment of ``config`` with its Gabor bank (Gabor observations), built with ``functions``."""
    functions = _functions(functions)
    camera = Camera(fov_deg=config.fov_deg)
    bank = default_bank(
        (camera.height, camera.width),
        n_locations=config.n_locations,
        n_wavelengths=config.n_wavelengths,
        n_orientations=config.n_orientations,
        kernel=functions.get("gabor_kernel"),
        amplitudes=functions.get("gabor_amplitudes"),
    )
    return PlaceCellArenaEnv(
        config.layout, observation="gabor", fov_deg=config.fov_deg, bank=bank, step_reward=config.step_reward
    )


def make_view_cells(
    config: NavigationConfig, env: PlaceCellArenaEnv, functions: dict[str, Callable] | None = None
) -> ViewCells:
    functions = _functions(functions)
    azimuth_step = np.deg2rad(config.fov_deg) / config.n_locations
    return ViewCells(
        config.sigma,
        config.threshold,
        config.min_active,
        config.align,
        azimuth_step,
        rotation=functions.get("best_rotation"),
        recruit_rule=functions.get("should_recruit"),
    )


def explore(
    env: PlaceCellArenaEnv, cells: ViewCells, n_steps: int, rng: np.random.Generator, drift: int = 6
) -> np.ndarray:
    """A persistent random walk recruiting view cells; returns the visited positions."""
    features, info = env.reset(seed=int(rng.integers(2**31)))
    action = int(rng.integers(N_ACTIONS))
    positions = [info["position"]]
    for _ in range(n_steps):
        cells.observe(normalize(features), info["heading"], info["position"])
        before = info["position"]
        features, _, _, _, info = env.step(action)
        positions.append(info["position"])
        blocked = np.linalg.norm(info["position"] - before) < 0.5 * env.arena.step_length
        action = (
            int(rng.integers(N_ACTIONS)) if blocked else (action + int(rng.integers(-drift, drift + 1))) % N_ACTIONS
        )
    return np.array(positions)


def _unit(phi: np.ndarray) -> np.ndarray:
    """φ / ‖φ‖: the action cells read the population's pattern at unit length (a stable TD step size)."""
    return phi / max(float(np.linalg.norm(phi)), 1e-12)


def run_trial(
    env: PlaceCellArenaEnv,
    cells: ViewCells,
    agent: ActionCells,
    config: NavigationConfig,
    rng: np.random.Generator,
    learn: bool = True,
) -> tuple[int, bool, np.ndarray, int]:
    """One trial from a random start: (latency, reached, positions, shortest steps)."""
    features, info = env.reset(seed=int(rng.integers(2**31)))
    shortest = shortest_path_steps(env.arena, info["position"])
    positions = [info["position"]]
    phi = _unit(cells.observe(normalize(features), info["heading"], info["position"], learn=config.recruit_in_trials))
    action = agent.act(phi, rng)
    agent.reset_traces()
    for step in range(1, config.max_trial_steps + 1):
        features, reward, terminated, _, info = env.step(action)
        positions.append(info["position"])
        if terminated:
            if learn:
                agent.learn(phi, action, reward, None, None)
            return step, True, np.array(positions), shortest
        phi_next = _unit(
            cells.observe(normalize(features), info["heading"], info["position"], learn=config.recruit_in_trials)
        )
        next_action = agent.act(phi_next, rng)
        if learn:
            agent.learn(phi, action, reward, phi_next, next_action)
        phi, action = phi_next, next_action
    return config.max_trial_steps, False, np.array(positions), shortest


def run_experiment(
    config: NavigationConfig = NavigationConfig(),
    seed: int = 0,
    progress: bool = False,
    functions: dict[str, Callable] | None = None,
) -> NavigationResult:
    """Exploration, then ``n_trials`` trials; everything random comes from ``seed``.

    ``functions``: replacements for the five ex6 functions (see the module docstring).
    """
    functions = _functions(functions)
    rng = np.random.default_rng(seed)
    env = make_env(config, functions)
    cells = make_view_cells(config, env, functions)
    agent = ActionCells(
        N_ACTIONS,
        config.alpha,
        config.gamma,
        config.lam,
        config.width,
        config.method,
        config.policy,
        config.epsilon,
        config.beta,
        update=functions.get("ring_update"),
        neighbours=config.neighbours,
        trace=config.trace,
    )
    exploration = explore(env, cells, config.exploration_steps, rng)
    latencies, shortest, reached, trajectories = [], [], [], []
    for k in tqdm(range(config.n_trials), desc=f"seed {seed}", disable=not progress):
        agent.epsilon = schedule(config.epsilon, config.epsilon_final, k, config.n_trials)
        agent.width = schedule(config.width, config.width_final, k, config.n_trials)
        agent.beta = schedule(config.beta, config.beta_final, k, config.n_trials)
        latency, ok, positions, best = run_trial(env, cells, agent, config, rng)
        latencies.append(latency), reached.append(ok), trajectories.append(positions), shortest.append(best)
    return NavigationResult(
        config,
        seed,
        np.array(latencies),
        np.array(shortest),
        np.array(reached),
        trajectories,
        exploration,
        cells,
        agent,
        functions,
    )


def schedule(start: float, final: float | None, trial: int, n_trials: int) -> float:
    """start · (final/start)^(trial/(n_trials − 1)): geometric from the first to the last trial (final None: start)."""
    if final is None or start <= 0 or n_trials < 2:
        return start
    return float(start * (final / start) ** (trial / (n_trials - 1)))


def run_seeds(
    config: NavigationConfig, seeds, progress: bool = False, functions: dict[str, Callable] | None = None
) -> list[NavigationResult]:
    """The experiment for each seed (one process; a bar over seeds)."""
    return [
        run_experiment(config, int(s), functions=functions)
        for s in tqdm(list(seeds), desc="seeds", disable=not progress)
    ]


def ablation(config: NavigationConfig, name: str) -> NavigationConfig:
    """The lecture's ablations: "no_ring" (width 0), "no_alignment", "few_filters" (45 × 2 × 4)."""
    return {
        "full": config,
        "no_ring": replace(config, width=0.0),
        "no_alignment": replace(config, align=False),
        "few_filters": replace(config, n_wavelengths=2, n_orientations=4),
    }[name]


def policy_latencies(
    result: NavigationResult, n_starts: int = 10, seed: int = 1000, epsilon: float | None = None, learn: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Escape latencies of the learned policy (no recruitment) from ``n_starts`` random starts, and their
    shortest paths. ``epsilon`` None: the robot's own policy as the trials left it (softmax at its last β,
    or ε-greedy at its last ε); a number: ε-greedy with that ε (ε = 0 can loop at a wall forever).
    ``learn``: the robot goes on learning, trial after trial, on a copy of its action cells (the result is
    left as it was); False: frozen weights."""
    import copy

    env = make_env(result.config, result.functions)
    agent = copy.deepcopy(result.action_cells) if learn else result.action_cells
    saved = agent.epsilon, agent.policy
    if epsilon is not None:
        agent.epsilon, agent.policy = epsilon, "epsilon"
    config = replace(result.config, recruit_in_trials=False)
    rng = np.random.default_rng(seed)
    latencies, shortest = [], []
    try:
        for _ in range(n_starts):
            latency, _, _, best = run_trial(env, result.view_cells, agent, config, rng, learn=learn)
            latencies.append(latency), shortest.append(best)
    finally:
        agent.epsilon, agent.policy = saved
    return np.array(latencies), np.array(shortest)


def trials_to_criterion(result: NavigationResult, factor: float = 1.5, window: int = 3) -> float:
    """First trial k (1-based) from which ``window`` trials together take ≤ factor × their shortest paths.

    Σ_{i=k}^{k+window−1} latency_i ≤ factor · Σ shortest_i (one lucky start next to the goal does not count); inf if never.
    """
    kernel = np.ones(window)
    latency = np.convolve(result.latencies, kernel, mode="valid")
    shortest = np.convolve(np.maximum(result.shortest, 1), kernel, mode="valid")
    hits = np.flatnonzero(latency <= factor * shortest)
    return float(hits[0] + 1) if len(hits) else float("inf")


def greedy_direction_map(result: NavigationResult, spacing: float = 5.0, heading: float = 0.0):
    """argmax_a Q(s, a) seen from grid points (free, outside the goal): (points (n, 2), actions (n,))."""
    env = make_env(result.config, result.functions)
    width, height = env.arena.layout.size
    points, actions = [], []
    for y in np.arange(spacing, height, spacing):
        for x in np.arange(spacing, width, spacing):
            point = np.array([x, y])
            if env.arena.is_free(point[None])[0] and not env.arena.in_goal(point):
                env.arena.place(point, heading=heading)
                phi = _unit(result.view_cells.activities(normalize(env._observe())))
                points.append(point), actions.append(int(np.argmax(result.action_cells.q_values(phi))))
    return np.array(points), np.array(actions)


ABLATIONS = ("full", "no_ring", "no_alignment", "few_filters")


def run_ablations(
    config: NavigationConfig, seeds, names=ABLATIONS, progress: bool = False
) -> dict[str, list[NavigationResult]]:
    """The experiment for every ablation in ``names`` and every seed: {name: [result per seed]}."""
    return {
        name: run_seeds(ablation(config, name), seeds)
        for name in tqdm(list(names), desc="ablations", disable=not progress)
    }


def latency_ratio(result: NavigationResult, n_starts: int = 10, seed: int = 1000, learn: bool = True) -> float:
    """Σ escape latency / Σ shortest path over ``n_starts`` further trials after the run, with the robot's own
    policy as the trials left it (``learn``: it goes on learning as in the trials, False: frozen weights)."""
    latency, shortest = policy_latencies(result, n_starts, seed, learn=learn)
    return float(latency.sum() / max(shortest.sum(), 1))


def dimensions(result: NavigationResult) -> dict[str, tuple[int, str]]:
    """The model's sizes, from the pixels to the weights, beside the dimensions that matter (lecture's questions)."""
    env = make_env(result.config, result.functions)
    height, width = env.camera.height, env.camera.width
    return {
        "pixels per view": (height * width, "the lecture's robot: > 240 000"),
        "Gabor amplitudes F(t)": (
            env.bank.n_responses,
            f"{len(env.bank.locations)} locations × {env.bank.n_kernels} filters",
        ),
        "view cells φ_j": (result.n_cells, "recruited while exploring"),
        "action cells": (result.action_cells.n_actions, "movement directions on a ring"),
        "weights w_j(a)": (result.action_cells.weights.size, "120 × view cells"),
        "state: position + heading": (3, "what the view depends on"),
        "state after rotation alignment": (2, "the heading is taken out by the best shift"),
        "action: a direction": (1, "an angle; neighbours on the ring act alike"),
    }
