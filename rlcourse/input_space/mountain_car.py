"""Mountain Car with linear function approximation: gymnasium training loops and batch learning curves.

Two ways to run SARSA on Mountain Car:

* :func:`run_sarsa` — SARSA(0) on real gymnasium envs (``MountainCar-v0``), one run per seed stepped
  together, with ex1's four functions reached through batches of steps (:data:`Steps`): here
  (:func:`local_steps`) or in the student's process, so that the loop, the envs, their random streams and
  the statistic stay in the grader's. The exercise's learning question: :func:`learning_check`,
  configured by :data:`LEARNING_CHECK`.
* :func:`train_sarsa_lambda` / :func:`learning_curves` — SARSA(λ) for R independent runs at once on
  :class:`BatchMountainCar`, for the lecture's curves averaged over many runs.

:func:`greedy_evaluation` scores a learned Q on the registered ``MountainCar-v0`` (200-step cap).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.mountain_car import MountainCarEnv
from tqdm.auto import tqdm

from rlcourse.grading import probes as _probes
from rlcourse.input_space import features as _features
from rlcourse.input_space import linear as _linear
from rlcourse.input_space.features import FeatureMap
from rlcourse.input_space.linear import SarsaLambda, TraceKind
from rlcourse.policies import batch_epsilon_greedy

# Gymnasium's own constants, read from its env (not retyped).
_GYM_MC = MountainCarEnv()
MIN_POSITION: float = _GYM_MC.min_position
MAX_POSITION: float = _GYM_MC.max_position
MAX_SPEED: float = _GYM_MC.max_speed
GOAL_POSITION: float = _GYM_MC.goal_position
GOAL_VELOCITY: float = _GYM_MC.goal_velocity
FORCE: float = _GYM_MC.force
GRAVITY: float = _GYM_MC.gravity
LOW: np.ndarray = _GYM_MC.low.astype(float)  # observation box: (position, velocity)
HIGH: np.ndarray = _GYM_MC.high.astype(float)
N_ACTIONS: int = int(_GYM_MC.action_space.n)  # 0 push left, 1 no push, 2 push right
# The start interval is hard-coded inside MountainCarEnv.reset (not an attribute): position ~ U[-0.6, -0.4),
# velocity 0. tests/test_mountain_car.py checks gymnasium's resets against it.
RESET_LOW, RESET_HIGH = -0.6, -0.4


class BatchMountainCar:
    """R copies of gymnasium's ``MountainCarEnv`` dynamics, stepped at once with numpy.

    Why not gymnasium itself: the lecture's 100-run × 500-episode learning curve is 5.4·10⁶ environment
    steps; a Python loop over gymnasium envs (or its vector envs, which loop over copies) needs ~150 µs a
    step with the learner (~13 min, measured by the benchmark), far from the one-minute goal, so this class
    evaluates exactly gymnasium's update, with its constants, on arrays:

        v ← clip(v + (a − 1)·force − cos(3x)·gravity, −max_speed, max_speed)
        x ← clip(x + v, min_position, max_position);   v ← 0 if x = min_position and v < 0
        terminated = x ≥ goal_position and v ≥ goal_velocity;   reward −1 per step

    The state is float64 as inside gymnasium (its observations are the float32 rounding of it).
    A test checks step-for-step agreement with ``MountainCarEnv``. There is no step cap here.
    """

    def __init__(self, n_runs: int, rng: np.random.Generator | int | None = None):
        self.n_runs = n_runs
        self.rng = np.random.default_rng(rng)
        self.state = np.zeros((n_runs, 2))

    def reset(self, runs: np.ndarray | None = None) -> np.ndarray:
        """Start the given runs (boolean mask; all if None) at x ~ U[-0.6, -0.4), v = 0; returns all states."""
        runs = np.ones(self.n_runs, bool) if runs is None else np.asarray(runs, bool)
        self.state[runs, 0] = self.rng.uniform(RESET_LOW, RESET_HIGH, size=int(runs.sum()))
        self.state[runs, 1] = 0.0
        return self.state.copy()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply actions (R,) in {0, 1, 2}; returns (states (R, 2), rewards (R,), terminated (R,))."""
        position, velocity = self.state[:, 0], self.state[:, 1]
        velocity = velocity + ((np.asarray(action) - 1) * FORCE + np.cos(3 * position) * (-GRAVITY))
        velocity = np.clip(velocity, -MAX_SPEED, MAX_SPEED)
        position = np.clip(position + velocity, MIN_POSITION, MAX_POSITION)
        velocity = np.where((position == MIN_POSITION) & (velocity < 0), 0.0, velocity)
        terminated = (position >= GOAL_POSITION) & (velocity >= GOAL_VELOCITY)
        self.state = np.stack([position, velocity], axis=1)
        return self.state.copy(), np.full(self.n_runs, -1.0), terminated


def make_env(max_episode_steps: int | None = None) -> gym.Env:
    """Gymnasium's ``MountainCar-v0``; ``max_episode_steps=None`` keeps its 200-step cap, an int replaces it."""
    if max_episode_steps is None:
        return gym.make("MountainCar-v0")
    return gym.make("MountainCar-v0", max_episode_steps=max_episode_steps)


# ----------------------------------------------------------------------------------------------------------
# SARSA(0) with ex1's four functions, several seeds stepped together (exercise ex1, q5)
# ----------------------------------------------------------------------------------------------------------

#: ``steps(obs, reward, terminated, updates, follows, seeds, weights, phi, action, centers, widths, epsilon,
#: alpha, gamma) -> values``: the four functions' values for a batch of steps, as
#: :func:`rlcourse.grading.probes.sarsa_steps` computes them (its arguments after the four functions).
#: :func:`local_steps` calls them here; the grader's (``rlcourse.grading.harness_ex1``) sends each batch to the
#: student's process in one message, so the loop below, the environments, their random streams and the
#: statistic stay in the grader's process while the student's functions run in theirs, and every value they
#: return comes back to be checked.
Steps = Callable[..., list]


class LearningCheckError(ValueError):
    """One of the four functions returned what the training loop cannot use (says which, what, on which input)."""


def local_steps(rbf_features: Callable, q_values: Callable, epsilon_greedy: Callable, sarsa_update: Callable) -> Steps:
    """:data:`Steps` that call the four functions here, in this process."""
    return partial(_probes.sarsa_steps, rbf_features, q_values, epsilon_greedy, sarsa_update)


def real_array(value, shape: tuple, what: str, error: type[Exception] = LearningCheckError) -> np.ndarray:
    """``value`` (a function's return value) as a float array of ``shape``; else ``error`` saying ``what`` came
    back (a list or tuple of numbers is accepted, as from the wire)."""
    if isinstance(value, (list, tuple)):
        try:
            value = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            pass
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "iuf":
        kind = f"an array of dtype {value.dtype}" if isinstance(value, np.ndarray) else f"{value!r:.60}"
        raise error(f"{what}: expected a real array of shape {shape}, got {kind}")
    if value.shape != shape:
        raise error(f"{what}: expected shape {shape}, got shape {value.shape}")
    return np.asarray(value, dtype=float)


def _action(value, n_actions: int, what: str) -> int:
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 0 <= value < n_actions:
        raise LearningCheckError(f"{what}: expected an int action in 0..{n_actions - 1}, got {value!r:.100}")
    return int(value)


@dataclass
class _Run:
    """One seed's training run: its env, its agent's random stream, and where it is in its loop."""

    env: gym.Env
    rng: np.random.Generator  # the agent's stream: it seeds a fresh Generator for each epsilon_greedy call
    weights: np.ndarray
    start: np.ndarray  # the weights when the episode began
    obs: np.ndarray  # the observation whose features come next
    phi: np.ndarray | None = None  # features and action of the state the env last stepped from
    action: int = 0  # (phi None: the episode has not taken its first step yet)
    reward: float = 0.0
    terminated: bool = False
    over: bool = False  # the last step ended the episode (terminated, or max_steps)
    episode: int = 0
    t: int = 0  # steps of this episode
    total: int = 0  # steps of the run


@dataclass(frozen=True)
class _Problem:
    centers: np.ndarray
    widths: np.ndarray
    alpha: float
    gamma: float
    epsilon: float
    budget: int | None  # max_total_steps


def run_sarsa(
    steps_fn: Steps,
    *,
    seeds: tuple[int, ...],
    episodes: int,
    centers: np.ndarray,
    widths: np.ndarray,
    alpha: float,
    gamma: float = 1.0,
    epsilon: float = 0.0,
    max_steps: int = 10_000,
    max_total_steps: int | None = None,
    verify: bool = False,
    time_budget: float | None = None,
) -> np.ndarray:
    """Semi-gradient SARSA(0) on gymnasium's ``MountainCar-v0``, one run per seed; steps per episode
    (len(seeds), episodes).

    Per step of a run: φ' = rbf_features(s', centers, widths); a' = epsilon_greedy(q_values(w, φ'), ε, rng);
    w ← sarsa_update(w, φ, a, r, φ', a', terminated, α, γ). Weights start at 0 (optimistic for reward −1).
    An episode ends when the env terminates, or after ``max_steps`` steps (counted ``max_steps``). If the
    Q-values or the updated weights are not finite (a diverging learner), that run stops: the episode and all
    later ones count ``max_steps``. So do the episodes after one whose updates left the weights as they were
    (nothing learnt: every correct update changes them, δ = −1 at the first step), and those of a run out of
    its ``max_total_steps`` steps (a budget: a learner far slower than the reference is not waited for).
    ``seed`` seeds the env's first reset and the agent's stream; each epsilon_greedy call gets a fresh
    ``numpy.random.default_rng(s)``, s the stream's next draw, built where the functions run.
    Raises :class:`LearningCheckError` when a function returns a value of the wrong kind or shape.

    Unverified (the preview), the runs are stepped together with the functions' own values: one batch of
    :data:`Steps` is one step of every live run. ``verify`` (the grader's run, ε = 0 only): the runs are the
    references' runs and every value of the functions must be theirs (:func:`_verified_runs`); returned values
    that merely have the right shape (a hand-coded controller behind the student's functions) cannot drive
    the car. ``time_budget`` (s, the grader's): give up, with :class:`LearningCheckError`, once the pace so
    far would need more than twice that for the :data:`LEARNING_CHECK` ``reference_steps`` a passing run
    takes (a function printing a million lines per call is told so in seconds, not at the time limit).
    """
    if verify and epsilon != 0:
        raise ValueError("a verified run needs epsilon = 0 (its greedy actions are known in advance)")
    runs = []
    for seed in seeds:
        env = make_env(max_episode_steps=max_steps)
        weights = np.zeros((int(env.action_space.n), len(centers)))
        runs.append(_Run(env, np.random.default_rng(seed), weights, weights, env.reset(seed=seed)[0]))
    steps = np.full((len(runs), episodes), max_steps, dtype=int)
    live = list(range(len(runs))) if episodes > 0 else []
    problem = _Problem(centers, widths, alpha, gamma, epsilon, max_total_steps)
    try:
        with np.errstate(all="ignore"):  # a diverging learner is detected below, not by floating-point warnings
            (_verified_runs if verify else _lockstep_runs)(steps_fn, runs, live, steps, problem, time_budget)
    finally:
        for run in runs:
            run.env.close()
    return steps


def _keep_pace(seconds: float, done: int, budget: float | None) -> None:
    """Raise once ``done`` steps in ``seconds`` (5 s at least) project past twice ``budget`` for a passing run."""
    needed = LEARNING_CHECK.reference_steps
    if budget is not None and seconds > 5 and seconds / done * needed > 2 * budget:
        raise LearningCheckError(
            f"far too slow to learn in time: {done} steps of the runs took {seconds:.0f} s; at this pace the "
            f"{needed} steps a passing run takes would need {seconds / done * needed:.0f} s (the check has "
            f"{budget:.0f} s; the reference functions take about 0.1 ms a step): no printing, no copies of big "
            "arrays, nothing but the computation in the four functions"
        )


@dataclass
class _Asked:
    """One step's inputs, as the functions get them, and the raw values they returned."""

    obs: np.ndarray
    weights: np.ndarray
    update: tuple | None  # (φ, a, r, terminated) of the transition that led here; None on a first step
    seed: int
    follows: bool = False  # the batch's previous step is this run's previous step: w, φ, a are its own
    values: tuple = ()  # (φ', Q, action, weights or None) checked for kind and shape


def _ask_at(run: _Run, follows: bool = False) -> _Asked:
    update = (run.phi, run.action, run.reward, run.terminated) if run.phi is not None else None
    return _Asked(run.obs, run.weights, update, int(run.rng.integers(2**63)), follows)


def _ask(steps_fn: Steps, asked: list[_Asked], problem: _Problem) -> None:
    """The functions' values at each of ``asked``, in one batch; each checked for kind and shape. A step that
    follows its run's previous one is sent without w, φ and a (see :func:`rlcourse.grading.probes.sarsa_steps`)."""
    n_actions, n_features = asked[0].weights.shape
    starts = [a for a in asked if not a.follows]
    prev = [a.update or (np.zeros(n_features), 0, 0.0, False) for a in asked]
    values = steps_fn(
        np.stack([a.obs for a in asked]),
        np.array([p[2] for p in prev], dtype=float),
        np.array([p[3] for p in prev]),
        np.array([a.update is not None for a in asked]),
        np.array([a.follows for a in asked]),
        np.array([a.seed for a in asked], dtype=np.int64),
        np.stack([a.weights for a in starts]),
        np.stack([a.update[0] if a.update else np.zeros(n_features) for a in starts]),
        np.array([a.update[1] if a.update else 0 for a in starts], dtype=np.int64),
        problem.centers,
        problem.widths,
        problem.epsilon,
        problem.alpha,
        problem.gamma,
    )
    if not (
        isinstance(values, list)
        and len(values) == len(asked)
        and all(isinstance(v, list) and len(v) == 4 for v in values)
    ):
        raise LearningCheckError(
            f"a batch of {len(asked)} steps came back as {type(values).__name__} "
            f"{len(values) if isinstance(values, list) else ''} (not one list of 4 each)"
        )
    for a, (phi, q, action, weights) in zip(asked, values):
        a.values = (
            real_array(
                phi,
                (n_features,),
                f"rbf_features returned, for one state of shape {np.shape(a.obs)} and {n_features} centres, a value",
            ),
            real_array(
                q,
                (n_actions,),
                f"q_values returned, for weights of shape {(n_actions, n_features)} and "
                f"features of shape ({n_features},), a value",
            ),
            action,
            None
            if a.update is None
            else real_array(
                weights, a.weights.shape, f"sarsa_update returned, for weights of shape {a.weights.shape}, a value"
            ),
        )


def _advance(run: _Run, i: int, phi: np.ndarray, action: int, steps: np.ndarray, budget: int | None) -> bool:
    """After a step's values (``run.weights`` already updated): end the episode (and start the next, unless
    the runs are over or nothing was learnt) or step the env with ``action``. Whether the run goes on."""
    if run.over:
        steps[i, run.episode] = run.t
        run.episode += 1
        if run.episode < steps.shape[1] and not np.array_equal(run.weights, run.start):  # else nothing learnt
            run.obs, run.phi, run.over, run.t, run.start = run.env.reset()[0], None, False, 0, run.weights
            return True
        return False
    if budget is not None and run.total >= budget:
        return False  # out of steps: this episode and the later ones count max_steps
    run.phi, run.action = phi, action
    run.obs, run.reward, run.terminated, truncated, _ = run.env.step(action)
    run.t += 1
    run.total += 1
    run.over = bool(run.terminated or truncated)
    return True


def _lockstep_runs(steps_fn, runs, live, steps, problem: _Problem, time_budget) -> None:
    """The runs with the functions' own values, one step of every live run per batch."""
    start, done = time.perf_counter(), 0
    while live:
        asked = [_ask_at(runs[i]) for i in live]
        _ask(steps_fn, asked, problem)
        still = []
        for i, a in zip(live, asked):
            run, (phi, q, action, weights) = runs[i], a.values
            if not np.isfinite(q).all():
                continue  # diverged: this episode and the later ones count max_steps
            action = _action(action, len(q), f"epsilon_greedy returned, for Q-values of shape ({len(q)},)")
            if weights is not None:
                if not np.isfinite(weights).all():
                    continue
                run.weights = weights
            if _advance(run, i, phi, action, steps, problem.budget):
                still.append(i)
        live = still
        done += 1
        _keep_pace(time.perf_counter() - start, done, time_budget)


RTOL, ATOL = 1e-6, 1e-9  # a verified value's tolerance; actions within it of the best one are ties


def _close(got: np.ndarray, want: np.ndarray, rtol: float = RTOL, atol: float = ATOL) -> bool:
    """``np.allclose(got, want, rtol, atol)``, its test done directly first: allclose's own checks cost more
    than the whole step here, and only a value that fails the direct test (a wrong one, or an inf) needs them."""
    if (np.abs(got - want) <= atol + rtol * np.abs(want)).all():
        return True
    return bool(np.allclose(got, want, rtol=rtol, atol=atol))


@dataclass
class _Planned:
    """A step of a verified run as the references take it: what the student's functions must return there."""

    where: str
    asked: _Asked
    phi: np.ndarray
    q: np.ndarray
    action: int | None  # None: a tie (within tolerance) that the student's epsilon_greedy breaks
    after: np.ndarray | None = None  # the weights after this step's update


def _verified_runs(steps_fn, runs, live, steps, problem: _Problem, time_budget, most: int = 256) -> None:
    """The references' runs, each value of the student's functions compared with theirs on the same inputs.

    With ε = 0 every action is the greedy one, known in advance except at a tie: the checker takes each run's
    steps with the references up to its next tie (at most ``most`` steps a run), sends all those steps in one
    batch, and compares every value in order; at a tie the student's epsilon_greedy chooses (any greedy action
    is right) and the run goes on from its choice. A run is thus the references' run with the student's
    tie-breaking, as it would be in lock step with a correct student, at up to ``most`` steps per round trip
    instead of one (the references' runs meet a tie about ten times). The first value that differs stops the
    loop with :class:`LearningCheckError` naming the function and the step (an update that bootstraps through
    the terminal step, at the first goal). A batch grows from 8 steps a run while it takes < 0.1 s (slow
    functions keep to small ones, well inside the per-call time limit)."""
    start, done, size = time.perf_counter(), 0, 8
    while live:
        plans: dict[int, list[_Planned]] = {i: [] for i in live}
        ended = set()
        for i in live:
            while len(plans[i]) < size:
                step = _plan_step(runs[i], problem, follows=bool(plans[i]))
                plans[i].append(step)
                if step.action is None:
                    break  # the rest of this run waits for the student's choice
                if not _take(runs[i], i, step, step.action, steps, problem):
                    ended.add(i)
                    break
        asked = time.perf_counter()
        _ask(steps_fn, [step.asked for i in live for step in plans[i]], problem)
        size = min(2 * size, most) if time.perf_counter() - asked < 0.1 else size
        live = [i for i in live if _settle(runs[i], i, plans[i], steps, problem) and i not in ended]
        done += max(len(plan) for plan in plans.values())
        _keep_pace(time.perf_counter() - start, done, time_budget)


def _plan_step(run: _Run, problem: _Problem, follows: bool) -> _Planned:
    """The references' features, Q-values and greedy action (None at a tie) at the run's observation;
    ``follows``: the batch holds the run's previous step."""
    phi = _features.rbf_features(run.obs, problem.centers, problem.widths)
    q = _linear.q_values(run.weights, phi)
    greedy = np.flatnonzero(q.max() - q <= ATOL + RTOL * abs(q.max()))
    return _Planned(
        f"episode {run.episode + 1}, step {run.t + 1}",
        _ask_at(run, follows),
        phi,
        q,
        int(greedy[0]) if len(greedy) == 1 else None,
    )


def _take(run: _Run, i: int, step: _Planned, action: int, steps: np.ndarray, problem: _Problem) -> bool:
    """Take a planned step with ``action``: the references' update, then :func:`_advance`."""
    if step.asked.update is not None:
        phi, a, reward, terminated = step.asked.update
        step.after = run.weights = _linear.sarsa_update(
            run.weights, phi, a, reward, step.phi, action, terminated, problem.alpha, problem.gamma
        )
    return _advance(run, i, step.phi, action, steps, problem.budget)


def _settle(run: _Run, i: int, plan: list[_Planned], steps: np.ndarray, problem: _Problem) -> bool:
    """Compare the values at a run's planned steps with the references', in order; a tie's step is then taken
    with the student's action. False when that step ended the run."""
    live = True
    for step in plan:
        phi, q, action, weights = step.asked.values
        if not _close(phi, step.phi):
            raise LearningCheckError(f"rbf_features differs from the reference at {step.where}")
        if not _close(q, step.q):
            raise LearningCheckError(f"q_values differs from the reference (weights @ phi) at {step.where}")
        action = _action(action, len(q), f"epsilon_greedy returned, for Q-values of shape ({len(q)},)")
        if not _close(step.q[action], step.q.max()):
            raise LearningCheckError(
                f"epsilon_greedy with epsilon = 0 chose action {action}, not a greedy one, "
                f"at {step.where} (Q-values {np.round(step.q, 4)})"
            )
        if step.action is None:  # the tie this run waited at: the student's choice
            live = _take(run, i, step, action, steps, problem)
        if weights is not None and not _close(weights, step.after):
            raise LearningCheckError(f"sarsa_update differs from the reference at {step.where}")
    return live


@dataclass(frozen=True)
class LearningCheckConfig:
    """The learning question's fixed configuration and threshold (ex1 q5).

    Plain SARSA(0) (no traces) through :func:`run_sarsa` on ``MountainCar-v0`` without its 200-step cap,
    Gaussian RBF on an ``n_per_dim`` × ``n_per_dim`` grid of cell centres over the observation box, σ =
    ``width_scale`` cell per dimension, ε = 0 (greedy; Q = 0 is optimistic for reward −1), at most ``max_steps``
    steps per episode and ``max_total_steps`` per run (a budget: unfinished episodes count ``max_steps``; so do
    those after an episode that left the weights unchanged, or once the Q-values or weights stop being finite).
    Each epsilon_greedy call gets a fresh Generator seeded from the run's stream (the check builds it in the
    student's process; ties are broken with it). Statistic: mean steps per episode over the ``last`` of
    ``episodes`` episodes, averaged over ``seeds``; pass when ≤ ``threshold``.

    The references' statistic, its spread over seeds and the time it takes are benchmark figures
    (``rlcourse bench input_space``, data/bench/input_space.json); what the check catches is the ex1 mistake
    catalogue's (``rlcourse validate ex1``). The grader's run compares every value with the reference on the same
    inputs (``verify``), so a wrong function or a hand-coded controller behind values of the right shapes stops at
    its first differing value. Mistakes that give the reference's values here pass this question and are caught by
    q2–q4's unit checks: Q-learning's max_a Q(s', a) instead of Q(s', a') (identical with ε = 0), argmax without
    random tie-breaking, np.random instead of rng, a random action that excludes the greedy one.
    """

    seeds: tuple[int, ...] = (0, 1, 2)
    episodes: int = 40
    last: int = 10
    threshold: float = 200.0
    n_per_dim: int = 8
    width_scale: float = 0.6
    alpha: float = 0.5
    gamma: float = 1.0
    epsilon: float = 0.0
    max_steps: int = 1_000
    max_total_steps: int = 15_000
    reference_steps: int = 7_000  # steps a passing run takes at least (the verified run's batch plan is sized by it)


LEARNING_CHECK = LearningCheckConfig()


def learning_check_features() -> tuple[np.ndarray, np.ndarray]:
    """Centres (64, 2) and widths (2,) of :data:`LEARNING_CHECK`'s RBF grid."""
    return _features.rbf_grid(LOW, HIGH, LEARNING_CHECK.n_per_dim, LEARNING_CHECK.width_scale)


def learning_check_run(
    steps_fn: Steps,
    seeds: tuple[int, ...] = LEARNING_CHECK.seeds,
    episodes: int = LEARNING_CHECK.episodes,
    verify: bool = False,
    time_budget: float | None = None,
) -> np.ndarray:
    """Steps per episode (len(seeds), episodes) of :func:`run_sarsa` in the fixed configuration
    :data:`LEARNING_CHECK`, the four functions reached through ``steps_fn`` (``verify``, ``time_budget``: see
    :func:`run_sarsa`).

    Pass/fail: ``learning_statistic(steps) <= LEARNING_CHECK.threshold``.
    """
    centers, widths = learning_check_features()
    cfg = LEARNING_CHECK
    return run_sarsa(
        steps_fn,
        seeds=tuple(seeds),
        episodes=episodes,
        centers=centers,
        widths=widths,
        alpha=cfg.alpha,
        gamma=cfg.gamma,
        epsilon=cfg.epsilon,
        max_steps=cfg.max_steps,
        max_total_steps=cfg.max_total_steps,
        verify=verify,
        time_budget=time_budget,
    )


def learning_check(
    rbf_features: Callable,
    q_values: Callable,
    epsilon_greedy: Callable,
    sarsa_update: Callable,
    seeds: tuple[int, ...] = LEARNING_CHECK.seeds,
    episodes: int = LEARNING_CHECK.episodes,
) -> np.ndarray:
    """:func:`learning_check_run` with the four functions called here: the same numbers as ex1 q5's check,
    which runs this loop in the grader and calls the student's functions in their process."""
    return learning_check_run(
        local_steps(rbf_features, q_values, epsilon_greedy, sarsa_update), seeds=seeds, episodes=episodes
    )


def learning_statistic(steps: np.ndarray, last: int = LEARNING_CHECK.last) -> float:
    """Mean steps per episode over the last ``last`` episodes, averaged over seeds (rows of ``steps``)."""
    return float(np.mean(np.asarray(steps)[:, -last:]))


# ----------------------------------------------------------------------------------------------------------
# SARSA(λ): a plain one-run loop on gymnasium, and the batch version over R runs
# ----------------------------------------------------------------------------------------------------------


@dataclass
class SarsaRuns:
    """R training runs of SARSA(λ) on Mountain Car (R = 1 for the plain loop)."""

    steps: np.ndarray  # (R, episodes) steps per episode
    weights: np.ndarray  # (R, n_actions, J) final weights
    features: FeatureMap


#: The benchmark's features: Gaussian RBF on two grids over (position, velocity) — 6 × 6 (coarse: generalises
#: far, learns fast) and 20 × 20 (fine: a near-optimal greedy policy), σ = 0.8 cell in each; J = 436.
DEFAULT_GRIDS: tuple = ((6, 0.8), (20, 0.8))


def default_features() -> FeatureMap:
    """Plain Gaussian RBF on :data:`DEFAULT_GRIDS` over gymnasium's observation box."""
    return FeatureMap.multigrid(LOW, HIGH, DEFAULT_GRIDS)


def mean_feature_sum(features: Callable[[np.ndarray], np.ndarray], resolution: int = 41) -> float:
    """‖φ‖₁ = Σ_j φ_j(s) averaged over a grid of states in the observation box (1 for normalised features)."""
    x, v = np.meshgrid(np.linspace(LOW[0], HIGH[0], resolution), np.linspace(LOW[1], HIGH[1], resolution))
    return float(np.mean(features(np.stack([x.ravel(), v.ravel()], axis=1)).sum(axis=1)))


@dataclass(frozen=True)
class SarsaLambdaConfig:
    """The SARSA(λ) agent of the lecture's Mountain Car runs (how it was tuned: data/input_space/TUNING.md;
    what it reaches: ``rlcourse bench input_space``). ``alpha`` is per unit of ‖φ‖₁ (:func:`mean_feature_sum`);
    ε = 0 is greedy, and Q = ``init`` = 0 at the start is optimistic for reward −1, which drives exploration."""

    lam: float = 0.95
    alpha: float = 1.0
    gamma: float = 1.0
    epsilon: float = 0.0
    trace: TraceKind = "replacing"
    init: float = 0.0


SARSA_LAMBDA = SarsaLambdaConfig()


def train_sarsa_lambda_plain(
    env: gym.Env,
    *,
    episodes: int,
    seed: int,
    features: FeatureMap | None = None,
    config: SarsaLambdaConfig = SARSA_LAMBDA,
    max_steps: int = 10_000,
) -> SarsaRuns:
    """SARSA(λ) one run at a time on a gymnasium env (the baseline the batch version beats): the same agent,
    :class:`~rlcourse.input_space.linear.SarsaLambda` with one run, stepped through ``env`` instead of
    :class:`BatchMountainCar`. Same rule and conventions as :func:`train_sarsa_lambda`.
    """
    features = features or default_features()
    rng = np.random.default_rng(seed)
    c = config
    agent = SarsaLambda(
        1,
        int(env.action_space.n),
        features.n_features,
        c.alpha / mean_feature_sum(features),
        c.gamma,
        c.lam,
        c.trace,
        c.init,
    )
    steps = np.zeros(episodes, dtype=int)
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        phi = features(obs)[None]
        action = agent.act(phi, c.epsilon, rng)
        for t in range(1, max_steps + 1):  # noqa: B007 (t, the episode's length, is read after the loop)
            obs, reward, terminated, truncated, _ = env.step(int(action[0]))
            phi_next = features(obs)[None]
            action_next = agent.act(phi_next, c.epsilon, rng)
            agent.update(phi, action, np.array([reward]), phi_next, action_next, np.array([terminated]))
            if terminated or truncated:
                break
            phi, action = phi_next, action_next
        agent.reset_traces(np.array([True]))
        steps[episode] = t
    return SarsaRuns(steps[None], agent.weights.copy(), features)


def train_sarsa_lambda(
    n_runs: int,
    episodes: int,
    seed: int | np.random.SeedSequence,
    *,
    features: FeatureMap | None = None,
    config: SarsaLambdaConfig = SARSA_LAMBDA,
    max_steps: int = 10_000,
    progress: bool = False,
) -> SarsaRuns:
    """SARSA(λ) on Mountain Car without a step cap, ``n_runs`` independent runs stepped together.

    Each run has its own weights, traces, car and episode counter; a run that ends an episode is reset
    at once, so runs drift apart in time, and a run that has finished ``episodes`` episodes is frozen.
    Episodes longer than ``max_steps`` are cut (counted as ``max_steps``; traces cleared).
    ``config.alpha`` is per unit of ‖φ‖₁ (:func:`mean_feature_sum`): the update is w ← w + (α/‖φ‖₁) δ z, as
    Sutton & Barto divide α by the number of tilings, so one α suits any grid (for normalised or one-hot
    features ‖φ‖₁ = 1).
    """
    features = features or default_features()
    c = config
    sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    env_seed, agent_seed = sequence.spawn(2)
    env, rng = BatchMountainCar(n_runs, np.random.default_rng(env_seed)), np.random.default_rng(agent_seed)
    agent = SarsaLambda(
        n_runs, N_ACTIONS, features.n_features, c.alpha / mean_feature_sum(features), c.gamma, c.lam, c.trace, c.init
    )
    steps = np.zeros((n_runs, episodes), dtype=int)
    episode = np.zeros(n_runs, dtype=int)
    t = np.zeros(n_runs, dtype=int)
    active = np.ones(n_runs, bool)
    runs_all = np.arange(n_runs)

    state = env.reset()
    phi = features(state)
    action = agent.act(phi, c.epsilon, rng)
    with tqdm(total=n_runs * episodes, disable=not progress, desc="SARSA(λ) episodes") as bar:
        while active.any():
            state, reward, terminated = env.step(action)
            phi_next = features(state)
            q_next = agent.q_values(phi_next)
            action_next = batch_epsilon_greedy(q_next, c.epsilon, rng)
            agent.update(
                phi,
                action,
                reward,
                phi_next,
                action_next,
                terminated,
                active=active,
                q_next=q_next[runs_all, action_next],
            )
            t += 1
            done = active & (terminated | (t >= max_steps))
            if done.any():
                steps[done, episode[done]] = t[done]
                episode[done] += 1
                t[done] = 0
                agent.reset_traces(done)
                state = env.reset(done)
                runs = np.flatnonzero(done)
                phi_next[runs] = features(state[runs])
                action_next[runs] = agent.act(phi_next[runs], c.epsilon, rng, runs=runs)
                active = episode < episodes
                bar.update(int(done.sum()))
            phi, action = phi_next, action_next
    return SarsaRuns(steps, agent.weights.copy(), features)


BLOCK_RUNS = 50  # runs simulated together in one process by learning_curves


def _block_steps(args: tuple) -> np.ndarray:
    n_runs, episodes, seed, kwargs = args
    return train_sarsa_lambda(n_runs, episodes, seed, **kwargs).steps


def learning_curves(
    n_runs: int,
    episodes: int,
    seed: int,
    *,
    n_jobs: int = 1,
    progress: bool = False,
    **kwargs,
) -> np.ndarray:
    """Steps per episode (n_runs, episodes) of :func:`train_sarsa_lambda` (keyword arguments pass through).

    Up to :data:`BLOCK_RUNS` runs are one batch (seeded with ``seed``, the same as ``train_sarsa_lambda``);
    more runs are split into blocks of that size, block b seeded by ``SeedSequence(seed).spawn(n)[b]``, and
    the blocks run in ``n_jobs`` processes. The numbers depend on ``seed`` only, never on ``n_jobs``.
    """
    if n_runs <= BLOCK_RUNS:
        return train_sarsa_lambda(n_runs, episodes, seed, progress=progress, **kwargs).steps
    sizes = [BLOCK_RUNS] * (n_runs // BLOCK_RUNS) + ([n_runs % BLOCK_RUNS] if n_runs % BLOCK_RUNS else [])
    jobs = [
        (size, episodes, child, kwargs) for size, child in zip(sizes, np.random.SeedSequence(seed).spawn(len(sizes)))
    ]
    if n_jobs <= 1:
        blocks = [_block_steps(job) for job in tqdm(jobs, disable=not progress, desc="blocks of runs")]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=n_jobs) as pool:
            blocks = list(
                tqdm(pool.map(_block_steps, jobs), total=len(jobs), disable=not progress, desc="blocks of runs")
            )
    return np.concatenate(blocks)


# ----------------------------------------------------------------------------------------------------------
# Greedy evaluation on the registered env
# ----------------------------------------------------------------------------------------------------------


def greedy_evaluation(
    weights: np.ndarray, features: Callable[[np.ndarray], np.ndarray], episodes: int = 100, seed: int = 0
) -> np.ndarray:
    """Returns (episodes,) of the greedy policy a = argmax_a Σ_j w_aj φ_j(s) on registered ``MountainCar-v0``.

    The registered env keeps its 200-step cap, so a return is in [−200, −1]; gymnasium's "solved"
    threshold is a mean ≥ −110 over 100 episodes. ``seed`` seeds the first reset.
    """
    env = make_env()
    returns = np.zeros(episodes)
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(int(np.argmax(weights @ features(obs))))
            returns[episode] += reward
            done = terminated or truncated
    env.close()
    return returns


def time_it(fn: Callable, *args, **kwargs) -> tuple[object, float]:
    """(fn(*args, **kwargs), wall-clock seconds)."""
    start = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - start
