"""Hidden checks of ex8 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

import numpy as np

from rlcourse.apprenticeship.irl import projection_step
from rlcourse.apprenticeship.terrain import grid_transitions
from rlcourse.arm.ilqr import lqr_backward
from rlcourse.grading.checks import check, expect, expect_array, public_checks

public = public_checks()  # the public module's helpers

_SEED = 800


def _random_mdp(rng, n_states, n_actions):
    return rng.integers(n_states, size=(n_states, n_actions))


def _random_policies(rng, T, n_states, n_actions):
    p = rng.random((T, n_states, n_actions)) + 0.05
    return p / p.sum(axis=2, keepdims=True)


# ---------------------------------------------------------------- q1


@check("q1", "random demonstrations and features, several discounts", weight=2)
def hidden_fe_random(student):
    rng = np.random.default_rng(_SEED)
    for m, T, k, gamma in ((7, 15, 4, 0.95), (3, 40, 2, 0.5), (12, 6, 5, 0.999)):
        features = rng.normal(size=(20, k))
        trajectories = rng.integers(20, size=(m, T))
        public.expect_feature_expectations(
            student,
            trajectories,
            features,
            gamma,
            f"{m} random trajectories of {T} states, {k} features, gamma={gamma}",
        )


@check("q1", "one demonstration, one state per demonstration, gamma = 0")
def hidden_fe_edges(student):
    rng = np.random.default_rng(_SEED + 1)
    features = rng.normal(size=(6, 3))
    for trajectories, gamma in ((rng.integers(6, size=(1, 9)), 0.8), (rng.integers(6, size=(5, 1)), 0.8)):
        public.expect_feature_expectations(
            student, trajectories, features, gamma, f"trajectories of shape {trajectories.shape}, gamma={gamma}"
        )
    trajectories = rng.integers(6, size=(4, 5))
    public.expect_feature_expectations(student, trajectories, features, 0.0, "gamma = 0: only the first states count")


# ---------------------------------------------------------------- q2


@check("q2", "random points in 5 dimensions, the projection beyond mu or behind mu_bar (the line, not the segment)")
def hidden_proj_line(student):
    rng = np.random.default_rng(_SEED + 2)
    cases = 0
    while cases < 4:
        mu_bar, mu, mu_expert = rng.normal(size=(3, 5))
        step = mu - mu_bar
        coefficient = step @ (mu_expert - mu_bar) / (step @ step)
        if 0.0 <= coefficient <= 1.0:
            continue
        cases += 1
        public.expect_projection(student, mu_bar, mu, mu_expert, f"random 5-d points, coefficient {coefficient:.2f}")


@check("q2", "mu = mu_bar (the new policy brings nothing new): mu_bar, without dividing by zero; then a real step")
def hidden_proj_degenerate(student):
    same = np.array([0.3, -1.2, 2.0])
    got = student.projection_step(same, same.copy(), np.array([1.0, 1.0, 1.0]))
    expect_array(
        got,
        projection_step(same, same, np.ones(3)),
        call="projection_step(mu_bar=mu=[0.3, -1.2, 2], mu_expert=[1, 1, 1])",
        hint="when (mu - mu_bar).(mu - mu_bar) = 0 there is no line: return mu_bar unchanged (no 0/0)",
    )
    public.expect_projection(student, same, np.array([1.3, -0.2, 2.5]), np.ones(3), "a step from the same mu_bar")


@check("q2", "the arguments are not changed (and the answer is right)")
def hidden_proj_no_mutation(student):
    mu_bar, mu, mu_expert = np.array([1.0, 2.0, 3.0]), np.array([2.0, 0.0, 1.0]), np.array([3.0, 3.0, 0.0])
    public.expect_projection(
        student, mu_bar, mu, mu_expert, "projection_step(mu_bar=[1, 2, 3], mu=[2, 0, 1], mu_expert=[3, 3, 0])"
    )
    expect(
        not student.last_mutated,
        f"projection_step changed its argument(s) {student.last_mutated}",
        call="projection_step(mu_bar=[1, 2, 3], mu=[2, 0, 1], mu_expert=[3, 3, 0])",
        hint="compute a new array (mu_bar + ...) instead of updating mu_bar in place (mu_bar += ...)",
    )


# ---------------------------------------------------------------- q3


@check("q3", "random MDPs (not grids), horizons 2 to 12", weight=2)
def hidden_svi_random(student):
    rng = np.random.default_rng(_SEED + 3)
    for n_states, n_actions, T in ((7, 3, 12), (4, 5, 2), (10, 2, 7)):
        next_state, reward = _random_mdp(rng, n_states, n_actions), rng.normal(size=n_states)
        public.expect_soft_values(
            student, next_state, reward, T, f"a random MDP of {n_states} states, {n_actions} actions, horizon {T}"
        )


@check("q3", "large rewards (a stable log-sum-exp)")
def hidden_svi_large(student):
    rng = np.random.default_rng(_SEED + 4)
    next_state, reward = grid_transitions(4), 400.0 * rng.normal(size=16)
    public.expect_soft_values(
        student,
        next_state,
        reward,
        8,
        "a 4 x 4 grid, rewards of size ~400, horizon 8",
        hint="exp(400) overflows: V = max_a Q + log sum_a exp(Q - max_a Q)",
    )


# ---------------------------------------------------------------- q4


@check("q4", "random MDPs and random policies from a random start", weight=2)
def hidden_sv_random(student):
    rng = np.random.default_rng(_SEED + 5)
    for n_states, n_actions, T in ((6, 3, 9), (11, 4, 4), (5, 2, 2)):
        next_state = _random_mdp(rng, n_states, n_actions)
        start = rng.random(n_states)
        public.expect_visitation(
            student,
            next_state,
            _random_policies(rng, T - 1, n_states, n_actions),
            start / start.sum(),
            f"a random MDP of {n_states} states, {n_actions} actions, {T - 1} random policies, a random start",
        )


@check("q4", "no policy (T = 1): only the start; one policy (T = 2) on a grid with bumps into the walls")
def hidden_sv_short(student):
    next_state = grid_transitions(2)
    start = np.array([0.1, 0.2, 0.3, 0.4])
    public.expect_visitation(
        student,
        next_state,
        np.zeros((0, 4, 4)),
        start,
        "state_visitation(grid_transitions(2), policies of shape (0, 4, 4), start=[0.1, 0.2, 0.3, 0.4])",
        hint="with no policy the only row is D_0 = start: shape (1, S)",
    )
    policies = _random_policies(np.random.default_rng(_SEED + 6), 1, 4, 4)
    public.expect_visitation(student, next_state, policies, start, "grid_transitions(2), one random policy")


# ---------------------------------------------------------------- q7


@check("q7", "random problems with x-u cost terms, more torques than states, and the reverse", weight=2)
def hidden_lqr_random(student):
    for seed, T, dx, du in ((11, 6, 4, 2), (12, 3, 2, 3), (13, 2, 1, 1)):
        F, f, C, c = public.lqr_problem(seed, T, dx, du, cross=True)
        public.expect_lqr(student, F, f, C, c, f"a random problem: T={T}, dx={dx}, du={du}, with cross terms")


@check("q7", "the arm's reaching cost on a linearised arm (6 states, 2 torques, 10 steps)")
def hidden_lqr_arm(student):
    from rlcourse.arm.cost import quadratic_cost

    rng = np.random.default_rng(_SEED + 7)
    T = 10
    C, c = quadratic_cost(np.array([10.0, 15.0]), horizon=T)
    F = np.concatenate([np.eye(6) + 0.05 * rng.normal(size=(T - 1, 6, 6)), 0.1 * rng.normal(size=(T - 1, 6, 2))], 2)
    f = 0.1 * rng.normal(size=(T - 1, 6))
    want = lqr_backward(F, f, C, c)
    got = student.lqr_backward(F, f, C, c)
    expect(isinstance(got, tuple) and len(got) == 3, "expected a tuple (K, k, Q_uu)", call="the arm's problem")
    for name, g, w in zip(("K", "k", "Q_uu"), got, want):
        expect_array(g, w, atol=1e-8, rtol=1e-6, call=f"the arm's problem: {name}")


# ---------------------------------------------------------------- q8


@check("q8", "maps that are not square (H != W), several images and maps", weight=2)
def hidden_fp_rect(student):
    rng = np.random.default_rng(_SEED + 8)
    for shape, alpha in (((3, 2, 5, 7), 1.5), ((1, 4, 6, 3), 0.7)):
        public.expect_feature_points(
            student, rng.normal(size=shape), alpha, f"random activations of shape {shape}, alpha={alpha}"
        )


@check("q8", "sharp maps: large alpha * activations (a stable softmax)")
def hidden_fp_sharp(student):
    rng = np.random.default_rng(_SEED + 9)
    public.expect_feature_points(
        student,
        20.0 * rng.normal(size=(2, 2, 8, 8)),
        50.0,
        "activations of size ~20, alpha = 50",
        hint="exp(1000) overflows: subtract each map's maximum before exp",
    )
