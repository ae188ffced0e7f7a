"""Public checks of ex1 (shipped to students). The references run here, in the checker's process."""

import numpy as np

from rlcourse.grading.checks import check, expect, expect_array, expect_equal
from rlcourse.grading.harness_ex1 import learning_steps, sampled_actions
from rlcourse.input_space.features import rbf_features
from rlcourse.input_space.linear import q_values, sarsa_update
from rlcourse.input_space.mountain_car import LEARNING_CHECK, learning_statistic

CENTERS = np.array([[-1.2, -0.07], [-0.5, 0.0], [0.1, 0.03], [0.6, 0.07], [-0.3, -0.02]])
WIDTHS = np.array([0.3, 0.02])  # position and velocity live on very different scales
WEIGHTS = np.array([[0.5, -1.0, 2.0, 0.0, 1.5], [-0.2, 0.3, -0.7, 1.1, 0.4], [1.0, 0.0, -0.5, 0.25, -1.0]])


# ---------------------------------------------------------------- q1 rbf_features


@check("q1", "one state")
def rbf_one_state(student):
    s = np.array([-0.45, 0.01])
    expect_array(
        student.rbf_features(s, CENTERS, WIDTHS),
        rbf_features(s, CENTERS, WIDTHS),
        call="states=[-0.45, 0.01] (shape (2,)), 5 centres, widths=[0.3, 0.02]",
        hint="phi_j = exp(-1/2 * sum_d ((s_d - c_jd) / sigma_d)**2), one value per centre",
    )


@check("q1", "a batch of states")
def rbf_batch(student):
    s = np.array([[-0.45, 0.01], [0.5, -0.05], [-1.2, 0.07], [0.0, 0.0]])
    expect_array(
        student.rbf_features(s, CENTERS, WIDTHS),
        rbf_features(s, CENTERS, WIDTHS),
        call="4 states (shape (4, 2)), 5 centres",
        hint="a batch of N states gives shape (N, J): broadcast states[:, None, :] against centers[None, :, :]",
    )


@check("q1", "a width per dimension", weight=2)
def rbf_widths(student):
    s = np.array([[0.1, 0.03], [0.2, 0.0]])
    widths = np.array([0.5, 0.01])
    expect_array(
        student.rbf_features(s, CENTERS, widths),
        rbf_features(s, CENTERS, widths),
        call="2 states, widths=[0.5, 0.01]",
        hint="divide each coordinate difference by its own width sigma_d before squaring",
    )


# ---------------------------------------------------------------- q2 q_values


@check("q2", "one state")
def q_one_state(student):
    phi = rbf_features(np.array([-0.45, 0.01]), CENTERS, WIDTHS)
    expect_array(
        student.q_values(WEIGHTS, phi),
        q_values(WEIGHTS, phi),
        call="weights (3, 5), phi (5,)",
        hint="Q(s, a) = sum_j w_aj phi_j(s), one value per action",
    )


@check("q2", "a batch of states")
def q_batch(student):
    phi = rbf_features(np.array([[-0.45, 0.01], [0.5, -0.05], [0.0, 0.0], [0.3, 0.02]]), CENTERS, WIDTHS)
    expect_array(
        student.q_values(WEIGHTS, phi),
        q_values(WEIGHTS, phi),
        call="weights (3, 5), phi (4, 5)",
        hint="for phi of shape (N, J) return shape (N, n_actions)",
    )


# ---------------------------------------------------------------- q3 epsilon_greedy


@check("q3", "greedy when epsilon = 0")
def eps_greedy(student):
    # the greedy action in a different place each time: a constant action cannot pass
    for seed, q in enumerate(([0.1, -2.0, 0.7, 0.3], [3.0, 1.0, -1.0], [-5.0, -1.0, -3.0, -2.0, -4.0]), start=1):
        acts = sampled_actions(student, q, 0.0, 100, seed=seed)
        best = int(np.argmax(q))
        expect(
            np.all(acts == best),
            f"expected action {best} every time, got "
            f"{np.bincount(acts, minlength=len(q)).tolist()} (counts of actions 0..{len(q) - 1} over 100 calls)",
            call=f"q={q}, epsilon=0",
            hint="with epsilon = 0 always return an argmax of q",
        )


@check("q3", "ties broken at random")
def eps_ties(student):
    acts = sampled_actions(student, [1.0, 3.0, 3.0], 0.0, 600, seed=2)
    counts = np.bincount(acts, minlength=3)
    expect(
        counts[0] == 0 and min(counts[1:]) >= 240,
        f"expected actions 1 and 2 about 300 times each, got counts {counts.tolist()} of actions 0..2",
        call="q=[1, 3, 3], epsilon=0, 600 calls",
        hint="np.argmax always takes the first maximum; choose among np.flatnonzero(q == q.max()) with rng",
    )


@check("q3", "explores with probability epsilon")
def eps_explores(student):
    acts = sampled_actions(student, [0.0, 5.0, 0.0, 0.0], 0.4, 4000, seed=3)
    freq = np.bincount(acts, minlength=4) / len(acts)
    expected = np.array([0.1, 0.7, 0.1, 0.1])  # eps/4 each, plus 1 - eps for the greedy action
    expect(
        np.all(np.abs(freq - expected) < 0.035),
        f"expected action frequencies {expected.tolist()}, got {np.round(freq, 3).tolist()}",
        call="q=[0, 5, 0, 0], epsilon=0.4, 4000 calls",
        hint="the random action is drawn among ALL actions, the greedy one included",
    )


@check("q3", "the same seed gives the same actions")
def eps_seeded(student):
    # pays only with right actions too: their frequencies must be those of epsilon-greedy
    first = sampled_actions(student, [0.0, 1.0, 0.0], 0.5, 600, seed=4)
    second = sampled_actions(student, [0.0, 1.0, 0.0], 0.5, 600, seed=4)
    freq = np.bincount(first, minlength=3) / len(first)
    expected = np.array([1 / 6, 2 / 3, 1 / 6])
    expect(
        np.all(np.abs(freq - expected) < 0.06),
        f"expected action frequencies {np.round(expected, 3).tolist()}, got {np.round(freq, 3).tolist()}",
        call="q=[0, 1, 0], epsilon=0.5, 600 calls with rng=default_rng(4)",
        hint="with probability epsilon a uniformly random action (any of them), else the greedy one",
    )
    expect(
        np.array_equal(first, second),
        "two runs with the same seed chose different actions",
        call="q=[0, 1, 0], epsilon=0.5, rng=default_rng(4) twice",
        hint="draw every random number from the rng argument, not from np.random or random",
    )


# ---------------------------------------------------------------- q4 sarsa_update


def _transition(seed, n_actions=3, terminated=False, action=0, action_next=2):
    rng = np.random.default_rng(seed)
    phi, phi_next = rbf_features(rng.uniform([-1.2, -0.07], [0.6, 0.07], size=(2, 2)), CENTERS, WIDTHS)
    return dict(
        weights=rng.normal(size=(n_actions, len(CENTERS))),
        phi=phi,
        action=action,
        reward=-1.0,
        phi_next=phi_next,
        action_next=action_next,
        terminated=terminated,
        alpha=0.1,
        gamma=0.9,
    )


def _expect_update(student, args, call, hint):
    got = student.sarsa_update(*args.values())
    expect_array(got, sarsa_update(*args.values()), call=call, hint=hint)


@check("q4", "a non-terminal step", weight=2)
def sarsa_step(student):
    args = _transition(10)
    _expect_update(
        student,
        args,
        "a=0, r=-1, a'=2 (not the greedy next action), alpha=0.1, gamma=0.9",
        "delta = r + gamma * Q(s', a') - Q(s, a) uses the next action a' actually chosen (not the max), "
        "and w[a] += alpha * delta * phi(s) changes only row a",
    )


@check("q4", "a terminal step")
def sarsa_terminal(student):
    args = _transition(11, terminated=True)
    _expect_update(
        student,
        args,
        "terminated=True, r=-1",
        "at a terminal transition the target is r alone: do not add gamma * Q(s', a')",
    )


@check("q4", "the input weights are not modified")
def sarsa_pure(student):
    args = _transition(12, action=1, action_next=1)
    # pays only with the right new weights too
    _expect_update(student, args, "a=1, r=-1, a'=1, alpha=0.1, gamma=0.9", "w[a] += alpha * delta * phi(s)")
    expect_equal(
        student.last_mutated,
        [],
        call="a non-terminal step",
        hint="copy the weights (np.array(weights, dtype=float)) before changing them",
    )


# ---------------------------------------------------------------- q5 learning


@check("q5", "learns to reach the goal", weight=1)
def learns(student):
    cfg = LEARNING_CHECK
    steps = learning_steps(student)  # the loop, gymnasium and the statistic run here; the four functions there
    stat = learning_statistic(steps)
    episodes = f"{cfg.episodes - cfg.last + 1}-{cfg.episodes}"
    expect(
        stat <= cfg.threshold,
        f"mean steps per episode over episodes {episodes} was {stat:.0f}; it must be at most "
        f"{cfg.threshold:.0f} (first episodes: {np.asarray(steps)[:, :3].tolist()}; an episode counts "
        f"{cfg.max_steps} when it is longer, or unfinished after a run's {cfg.max_total_steps} steps, or "
        "after the Q-values or weights stop being finite, or after an episode that left the weights unchanged)",
        call=f"seeds {list(cfg.seeds)}, {cfg.episodes} episodes each",
        hint="if q1-q4 pass, look at the sign of the update and at which rows of the weights change",
    )
