"""RL example 1 of the lecture: 16 discrete states + goal, up to 6 actions, 18 linear features.

The lecture writes Q(a, X) = Σ_j w_j x_j with "18 parameters"; with one weight per feature and no action in the
sum every action would have the same value. The course reads it as a weight row per action, Q(a, X) = Σ_j w_aj x_j:
6 × 18 = 108 weights, the lecture's 18 per action. The coding:

    x_1 … x_16  one-hot of the state
    x_17        = 0.5·(z + 1)      an affine function of the state's coordinate z ∈ [−1, 1]
    x_18        = 0.1              a bias

The one-hot part alone is a table: what is learnt in one state stays there. x_17 and x_18 are
shared by all states: an action that led to reward in one state becomes more attractive in every
state, the more so the larger z, and values rise with z. The coding thus answers 'yes' to the
lecture's questions 1 and 2 (neighbouring states want the same action; an action that found the
reward is probably good elsewhere too) and bets that the goal lies towards large z.

The environment (the lecture's figure is not in the text; this is our reading of it): 16 cells
of a hexagonal board, 4 rows × 4 columns, every other row shifted by half a cell, so a cell has up
to 6 neighbours — E, NE, NW, W, SW, SE, fewer at the border: 'up to 6 actions'. z is the height of
the row, −1 (bottom) … +1 (top). Reaching the goal gives reward 1 and ends the episode; every other
step gives 0. An action that would leave the board or cross a wall is not available
(``info["action_mask"]``); taking it anyway leaves the agent where it is. Two tasks:

    "climb"   the goal lies along the whole top edge (an upward step from the top row reaches it);
              episodes start in the bottom row. 'Go up' is right everywhere: the bias is right.
    "detour"  a wall hangs from the top edge down to row 1 between columns 1 and 2; the goal lies
              along the top edge right of the wall; episodes start in the top row left of it. The
              way leads down first, under the wall, and up again on the other side: the action
              that finds the reward ('up') is wrong in half of the board and large z is a trap
              on the left. The bias is wrong.

The one-hot coding learns both by trial and error; the 18-feature coding learns the first in a
few episodes and the second more slowly than one-hot (see :func:`run_example1`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from tqdm.auto import tqdm

from rlcourse.policies import epsilon_greedy

N_ROWS, N_COLS = 4, 4
N_STATES = N_ROWS * N_COLS  # 16 board states; state = N_COLS·row + column, row 0 at the bottom
GOAL = N_STATES  # the 17th, terminal state
N_ACTIONS = 6
DIRECTIONS = ("E", "NE", "NW", "W", "SW", "SE")  # a ring: neighbouring directions are similar
TASKS = ("climb", "detour")
DETOUR_WALL_COL = 2  # "detour": the wall runs between columns 1 and 2, rows 1-3
MAX_EPISODE_STEPS = 30  # the registered TimeLimit

FeatureFn = Callable[[int, float], np.ndarray]


def state_z(state: int | np.ndarray) -> float | np.ndarray:
    """The coordinate z of a board state: the height of its row, z = 2·row/3 − 1 ∈ {−1, −⅓, ⅓, 1}."""
    row = np.asarray(state) // N_COLS
    z = 2.0 * row / (N_ROWS - 1) - 1.0
    return float(z) if np.ndim(z) == 0 else z


def neighbour(row: int, col: int, direction: str, task: str) -> int | None:
    """Board state one hexagonal step away; GOAL for a step onto the goal edge; None if blocked."""
    odd = row % 2  # odd rows are shifted half a cell to the right
    d_row, d_col = {
        "E": (0, 1),
        "W": (0, -1),
        "NE": (1, odd),
        "NW": (1, odd - 1),
        "SE": (-1, odd),
        "SW": (-1, odd - 1),
    }[direction]
    new_row, new_col = row + d_row, col + d_col
    if task == "detour":
        crosses = (col < DETOUR_WALL_COL) != (new_col < DETOUR_WALL_COL)
        if crosses and min(row, new_row) >= 1:  # the wall hangs from the top down to row 1
            return None
        if new_row == N_ROWS and new_col < DETOUR_WALL_COL:  # the goal edge is right of the wall
            return None
    if new_row == N_ROWS:
        return GOAL
    if 0 <= new_row < N_ROWS and 0 <= new_col < N_COLS:
        return N_COLS * new_row + new_col
    return None


def transition_table(task: str = "climb") -> np.ndarray:
    """next_state[s, a] for board state s and action a (index into DIRECTIONS).

    GOAL (16) for a step onto the goal edge, −1 where the action is not available (off the board or
    through the wall).
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; choose one of {', '.join(map(repr, TASKS))}")
    table = np.full((N_STATES, N_ACTIONS), -1, dtype=np.int64)
    for s in range(N_STATES):
        for a, direction in enumerate(DIRECTIONS):
            target = neighbour(s // N_COLS, s % N_COLS, direction, task)
            table[s, a] = -1 if target is None else target
    return table


def start_states(task: str = "climb") -> tuple[int, ...]:
    """Where episodes start (uniformly at random): the bottom row; for "detour" the top row left of the wall."""
    if task == "detour":
        return tuple(N_COLS * (N_ROWS - 1) + c for c in range(DETOUR_WALL_COL))
    return tuple(range(N_COLS))


_TABLES: dict[str, np.ndarray] = {}


def _transition_tables(task: str) -> np.ndarray:
    """:func:`transition_table`, computed once per task (read-only)."""
    if task not in _TABLES:
        table = transition_table(task)
        table.flags.writeable = False
        _TABLES[task] = table
    return _TABLES[task]


class SixteenStatesEnv(gym.Env):
    """Example 1: a hexagonal board of 16 states with the goal along the top edge (see module doc).

    Observation: the state index, 0..15 on the board, 16 = goal. ``info`` carries ``z`` (the
    state's coordinate; 5/3 for the goal, a row above the board) and ``action_mask`` (int8, 1 where
    the action is available).
    Reward 1 on reaching the goal, else 0.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, task: str = "climb", render_mode: str | None = None):
        self.task = task
        self.next_state = transition_table(task)
        self.observation_space = spaces.Discrete(N_STATES + 1)
        self.action_space = spaces.Discrete(N_ACTIONS)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}; got {render_mode!r}")
        self.render_mode = render_mode
        self.starts = start_states(task)
        self.state = self.starts[0]

    def action_mask(self, state: int) -> np.ndarray:
        """1 where the action is available in ``state`` (none in the goal)."""
        if state == GOAL:
            return np.zeros(N_ACTIONS, dtype=np.int8)
        return (self.next_state[state] >= 0).astype(np.int8)

    def _info(self) -> dict:
        z = 1.0 + 2.0 / (N_ROWS - 1) if self.state == GOAL else state_z(self.state)
        return {"z": z, "action_mask": self.action_mask(self.state)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start in a random bottom-row state, or in ``options["start"]``."""
        super().reset(seed=seed)
        if options and "start" in options:
            start = int(options["start"])
            if not 0 <= start < N_STATES:
                raise ValueError(f"start must be a board state 0..{N_STATES - 1}; got {start}")
            self.state = start
        else:
            self.state = int(self.np_random.choice(self.starts))
        return self.state, self._info()

    def step(self, action):
        action = int(action)
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in 0..{N_ACTIONS - 1}; got {action}")
        if self.state == GOAL:
            raise RuntimeError("the episode is over (goal reached): call reset()")
        target = self.next_state[self.state, action]
        if target >= 0:  # an unavailable action bumps into the border and changes nothing
            self.state = int(target)
        terminated = self.state == GOAL
        return self.state, float(terminated), terminated, False, self._info()

    def render(self):
        """ANSI text: the board, top row first (odd rows indented half a cell), '@' = the agent, '|' = wall."""
        if self.render_mode != "ansi":
            return None
        goal_edge = [self.next_state[N_COLS * (N_ROWS - 1) + c].max() == GOAL for c in range(N_COLS)]
        edge = "".join("====" if open_ else "    " for open_ in goal_edge)
        lines = ["    " + edge + (" goal (@)" if self.state == GOAL else " goal")]
        for row in range(N_ROWS - 1, -1, -1):
            cells = ""
            for c in range(N_COLS):
                s = N_COLS * row + c
                wall = c > 0 and self.next_state[s, DIRECTIONS.index("W")] < 0
                cells += (" |" if wall else "  ") + (" @" if s == self.state else f"{s:2d}")
            lines.append(("  " if row % 2 else "") + cells + f"      z = {state_z(N_COLS * row):+.2f}")
        return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Codings of the state.


def onehot_features(state: int, z: float) -> np.ndarray:
    """The tabular coding: x_1 … x_16 one-hot of the state (z unused)."""
    x = np.zeros(N_STATES)
    x[int(state)] = 1.0
    return x


def example1_features(state: int, z: float) -> np.ndarray:
    """The lecture's 18-dimensional coding X = (x_1, …, x_18) of a board state.

    x_1 … x_16 = one-hot of the state,   x_17 = 0.5·(z + 1),   x_18 = 0.1
    """
    state = int(state)
    if not 0 <= state < N_STATES:
        raise ValueError(f"state must be a board state 0..{N_STATES - 1}; got {state}")
    x = np.zeros(N_STATES + 2)
    x[state] = 1.0
    x[N_STATES] = 0.5 * (z + 1.0)
    x[N_STATES + 1] = 0.1
    return x


def feature_table(features: FeatureFn) -> np.ndarray:
    """X[s] = features(s, z_s) for the 16 board states, plus a zero row for the goal: shape (17, d).

    Computing the coding once per state keeps learning fast whatever the coding costs.
    """
    rows = [np.asarray(features(s, state_z(s)), dtype=float).ravel() for s in range(N_STATES)]
    if len({r.shape for r in rows}) != 1:
        raise ValueError("the coding must return vectors of one length for every state")
    table = np.vstack(rows + [np.zeros_like(rows[0])])
    if not np.all(np.isfinite(table)):
        raise ValueError("the coding returned a non-finite value")
    return table


# ---------------------------------------------------------------------------------------------
# Linear Q-learning.


@dataclass(frozen=True)
class QLearningConfig:
    """Hyper-parameters of linear Q-learning on example 1 (the same for every coding and task)."""

    alpha: float = 0.5  # learning rate η
    gamma: float = 0.9  # discount factor
    epsilon: float = 0.1  # ε-greedy exploration among the available actions
    n_episodes: int = 60
    max_steps: int = MAX_EPISODE_STEPS  # an episode that has not reached the goal by then is cut
    slack: int = 2  # 'learned': greedy walks need at most shortest path + slack steps


def distance_to_goal(task: str = "climb") -> np.ndarray:
    """Fewest steps from each state to the goal (breadth-first search backwards from it); shape (17,)."""
    next_state = _transition_tables(task)
    distance = np.full(N_STATES + 1, -1, dtype=np.int64)
    distance[GOAL] = 0
    frontier, d = [GOAL], 0
    while frontier:
        d += 1
        frontier = [s for s in range(N_STATES) if distance[s] < 0 and np.isin(next_state[s], frontier).any()]
        distance[frontier] = d
    return distance


def optimal_actions(task: str = "climb") -> np.ndarray:
    """optimal[s, a]: True where action a takes board state s one step closer to the goal; shape (16, 6)."""
    next_state = _transition_tables(task)
    distance = distance_to_goal(task)
    closer = distance[np.maximum(next_state, 0)] == distance[:N_STATES, None] - 1
    return closer & (next_state >= 0)


def greedy_path_lengths(weights: np.ndarray, features: np.ndarray, task: str) -> np.ndarray:
    """Longest greedy walk to the goal from each board state, ties counting as branches; shape (16,).

    L(s) = 1 + max over the tied greedy actions a of L(next(s, a)), L(goal) = 0. A state whose
    greedy walks can loop (with all-equal Q values, e.g. unexplored, they wander) never arrives and
    gets a huge length.
    """
    next_state = _transition_tables(task)
    q = np.where(next_state >= 0, features[:N_STATES] @ weights.T, -np.inf)  # (16, 6)
    greedy = q == q.max(axis=1, keepdims=True)
    never = np.iinfo(np.int64).max // 2
    length = np.full(N_STATES + 1, never, dtype=np.int64)
    length[GOAL] = 0
    for _ in range(N_STATES):  # a loop-free walk has at most 16 steps: 16 relaxations settle it
        successors = np.where(greedy, length[np.maximum(next_state, 0)], -1)
        length[:N_STATES] = np.minimum(1 + successors.max(axis=1), never)
    return length[:N_STATES]


def policy_reaches_goal(weights: np.ndarray, features: np.ndarray, task: str, slack: int = 2) -> bool:
    """Whether every greedy walk from every start state reaches the goal within shortest path + ``slack`` steps."""
    starts = list(start_states(task))
    shortest = distance_to_goal(task)[starts]
    return bool(np.all(greedy_path_lengths(weights, features, task)[starts] <= shortest + slack))


def q_learning_update(
    weights: np.ndarray,
    x: np.ndarray,
    action: int,
    reward: float,
    x_next: np.ndarray,
    mask_next: np.ndarray,
    terminated: bool,
    alpha: float,
    gamma: float,
) -> float:
    """One linear Q-learning step in place: w_a ← w_a + η δ X(s); returns δ.

    δ = r + γ max_{a' available in s'} w_a'·X(s') − w_a·X(s)     (δ = r − w_a·X(s) if s' is terminal)
    """
    target = reward
    if not terminated:  # the goal is terminal: nothing to bootstrap from
        target += gamma * np.max(np.where(mask_next > 0, weights @ x_next, -np.inf))
    delta = target - weights[action] @ x
    weights[action] += alpha * delta * x
    return float(delta)


def linear_q_learning(
    features: FeatureFn | np.ndarray,
    task: str = "climb",
    seed: int = 0,
    config: QLearningConfig = QLearningConfig(),
) -> dict:
    """Q-learning with a linear Q(s, a) = w_a · X(s) on ``rlcourse/SixteenStates-v0``.

        δ = r + γ max_{a' available} w_a'·X(s') − w_a·X(s)     (δ = r − w_a·X(s) at the goal)
        w_a ← w_a + η δ X(s)

    Weights start at 0; actions are ε-greedy among the available ones, greedy ties broken at
    random. After every episode the greedy policy is tested from every start state: it has
    learned when every greedy walk (ties branch) reaches the goal within the shortest path +
    ``config.slack`` steps.

    Args:
        features: a coding ``(state, z) -> X`` or its table from :func:`feature_table`.

    Returns:
        dict with ``steps`` (n_episodes,) steps per episode (the learning curve), ``learned``
        (n_episodes,) bool after each episode, ``episodes_to_learn`` (the first episode after which
        the greedy policy has learned; n_episodes + 1 if it never does) and the final ``weights``.
    """
    table = features if isinstance(features, np.ndarray) else feature_table(features)
    rng = np.random.default_rng(seed)
    env = gym.make("rlcourse/SixteenStates-v0", task=task, max_episode_steps=config.max_steps)
    starts = list(start_states(task))
    allowed = distance_to_goal(task)[starts] + config.slack
    weights = np.zeros((N_ACTIONS, table.shape[1]))
    steps = np.zeros(config.n_episodes, dtype=np.int64)
    learned = np.zeros(config.n_episodes, dtype=bool)
    for episode in range(config.n_episodes):
        state, info = env.reset(seed=seed if episode == 0 else None)
        done = False
        while not done:
            action = epsilon_greedy(weights @ table[state], config.epsilon, rng, info["action_mask"])
            next_state, reward, terminated, truncated, info = env.step(action)
            q_learning_update(
                weights,
                table[state],
                action,
                reward,
                table[next_state],
                info["action_mask"],
                terminated,
                config.alpha,
                config.gamma,
            )
            state, done = next_state, terminated or truncated
            steps[episode] += 1
        learned[episode] = np.all(greedy_path_lengths(weights, table, task)[starts] <= allowed)
    env.close()
    first = np.flatnonzero(learned)
    return {
        "steps": steps,
        "learned": learned,
        "episodes_to_learn": int(first[0]) + 1 if first.size else config.n_episodes + 1,
        "weights": weights,
    }


CODINGS: dict[str, FeatureFn] = {"one-hot (16)": onehot_features, "18 features": example1_features}


def run_example1(
    codings: dict[str, FeatureFn | np.ndarray] | None = None,
    tasks: Sequence[str] = TASKS,
    seeds: Sequence[int] = range(8),
    config: QLearningConfig = QLearningConfig(),
    progress: bool = False,
) -> dict[str, dict[str, dict[str, np.ndarray]]]:
    """Learning curves and episodes-to-learn of every coding on every task, over seeds.

    Returns ``results[task][coding]`` with ``steps`` (n_seeds, n_episodes) and
    ``episodes_to_learn`` (n_seeds,). Default codings: one-hot and the lecture's 18 features.
    """
    codings = CODINGS if codings is None else codings
    tables = {name: f if isinstance(f, np.ndarray) else feature_table(f) for name, f in codings.items()}
    results: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    jobs = [(task, coding) for task in tasks for coding in tables]
    for task, coding in tqdm(jobs, disable=not progress, desc="example 1"):
        runs = [linear_q_learning(tables[coding], task, seed, config) for seed in seeds]
        results.setdefault(task, {})[coding] = {
            "steps": np.stack([r["steps"] for r in runs]),
            "episodes_to_learn": np.array([r["episodes_to_learn"] for r in runs]),
        }
    return results


CHECK_SEEDS = tuple(range(8))


def example1_learning_check(features_fn: FeatureFn | np.ndarray, seeds: Sequence[int] = CHECK_SEEDS) -> dict:
    """Does a coding learn faster than one-hot where the bias is right, and not where it is wrong?

    Runs :func:`linear_q_learning` with ``features_fn`` (a coding or its :func:`feature_table`) and
    with one-hot on both tasks, same seeds and hyper-parameters. ``passed`` is True when the
    coding's mean episodes-to-learn is smaller than one-hot's on "climb" and not smaller on
    "detour". About 2 s for 8 seeds. ex5 q7 runs it in the checker's process on the table of the
    student's coding (the 16 rows come over the wire), so no number of it is computed where the
    student's code runs.

    Returns:
        dict with ``episodes_to_learn[task][coding]`` (means over seeds), the two comparisons,
        ``passed`` and the ``seeds``.
    """
    results = run_example1({"features": features_fn, "one-hot": onehot_features}, TASKS, seeds)
    mean = {
        task: {coding: float(np.mean(r["episodes_to_learn"])) for coding, r in res.items()}
        for task, res in results.items()
    }
    faster_right = mean["climb"]["features"] < mean["climb"]["one-hot"]
    faster_wrong = mean["detour"]["features"] < mean["detour"]["one-hot"]
    return {
        "episodes_to_learn": mean,
        "faster_where_bias_right": bool(faster_right),
        "faster_where_bias_wrong": bool(faster_wrong),
        "passed": bool(faster_right and not faster_wrong),
        "seeds": list(seeds),
    }


# ---------------------------------------------------------------------------------------------
# The five questions to ask before coding an RL problem, answered from the task's model.

FIVE_QUESTIONS = (
    "1) In similar (neighbouring) states, is the best action (likely to be) the same?",
    "2) If action a* finds the reward from state s, is a* probably good in other states as well?",
    "3) Are there rewards in many states, or only in a few goal states?",
    "4) Are rewards given for states or for state-action transitions?",
    "5) Is there a topology of actions that makes two actions 'similar'?",
)


def answer_five_questions(task: str = "climb") -> dict[str, dict]:
    """The five questions answered by looking at the task (its transition table and rewards).

    Each answer is a dict with a short ``answer`` and the ``evidence`` computed from the model:
    1) the fraction of neighbouring state pairs that share an optimal action; 2) the fraction of
    board states in which the action that enters the goal is optimal; 3) the number of rewarding
    transitions and states; 4) whether the reward depends on the action given the next state;
    5) the ring of directions and how often the optimal actions of a state are ring neighbours.
    """
    next_state = _transition_tables(task)
    optimal = optimal_actions(task)
    pairs = [(s, int(t)) for s in range(N_STATES) for t in next_state[s] if 0 <= t < N_STATES and s < t]
    shared = np.mean([np.any(optimal[s] & optimal[t]) for s, t in pairs])
    enter_goal = next_state == GOAL
    winning = np.flatnonzero(enter_goal.any(axis=0))  # actions that enter the goal
    good_elsewhere = np.mean(optimal[:, winning].any(axis=1))
    rewarding_states = int(np.sum(enter_goal.any(axis=1)))
    several = [np.flatnonzero(o) for o in optimal if o.sum() > 1]
    adjacent = [((a[1] - a[0]) % N_ACTIONS) in (1, N_ACTIONS - 1) for a in several]
    ring_neighbours = np.mean(adjacent) if several else 1.0
    return {
        FIVE_QUESTIONS[0]: {
            "answer": "yes" if shared > 0.75 else "often not",
            "evidence": f"{shared:.0%} of neighbouring state pairs share an optimal action",
        },
        FIVE_QUESTIONS[1]: {
            "answer": "yes" if good_elsewhere > 0.75 else "no",
            "evidence": f"the actions that enter the goal ({', '.join(DIRECTIONS[a] for a in winning)}) "
            f"are optimal in {good_elsewhere:.0%} of the states",
        },
        FIVE_QUESTIONS[2]: {
            "answer": "only in one goal state",
            "evidence": f"1 rewarding state (the goal), entered from {rewarding_states} of 16 states",
        },
        FIVE_QUESTIONS[3]: {
            "answer": "for reaching a state",
            "evidence": "r = 1 for every transition into the goal, whatever the action; 0 otherwise",
        },
        FIVE_QUESTIONS[4]: {
            "answer": "yes: the 6 directions form a ring",
            "evidence": f"{' → '.join(DIRECTIONS)} → {DIRECTIONS[0]}; where a state has "
            f"several optimal actions they are ring neighbours in "
            f"{ring_neighbours:.0%} of the cases",
        },
    }
