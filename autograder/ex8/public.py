"""Public checks of ex8 (shipped to students). The references run here, in the checker's process.

q5 and q6 are learning checks: Abbeel & Ng's projection method and Ziebart's MaxEnt IRL run here (the terrain, the
expert, value iteration, the gradient ascent and every statistic), calling only the student's pieces over the wire
(``student.NAME`` passed as the library loops' ``feature_expectations=`` ... parameters).
"""

import numpy as np

from rlcourse.apprenticeship import irl, maxent
from rlcourse.apprenticeship.irl import feature_expectations, projection_step
from rlcourse.apprenticeship.maxent import soft_value_iteration, state_visitation
from rlcourse.apprenticeship.terrain import grid_transitions
from rlcourse.arm.ilqr import lqr_backward
from rlcourse.grading.checks import check, expect, expect_array, verified

# What the library's loops may raise on a piece's malformed answers (wrong shape, NaN, an index out of range).
BAD_ANSWER = (ValueError, TypeError, IndexError, FloatingPointError, OverflowError, ZeroDivisionError)


def _shape_of(got):
    return np.shape(got) if isinstance(got, (np.ndarray, list, tuple)) else type(got).__name__


# ---------------------------------------------------------------- q1 feature_expectations

PHI3 = np.eye(3)
DEMOS3 = np.array([[0, 1, 2], [2, 2, 2]])  # the notebook's example: two demonstrations of 3 states
FE_HINT = (
    "mu_E = (1/m) sum_i sum_t gamma^t phi(s_t^(i)): the first state has weight gamma^0 = 1, the discount grows "
    "along each trajectory, and the sum over demonstrations is divided by their number m"
)


def expect_feature_expectations(student, trajectories, features, gamma, call, hint=FE_HINT):
    got = student.feature_expectations(trajectories, features, gamma)
    expect_array(got, feature_expectations(trajectories, features, gamma), call=call, hint=hint)


@check("q1", "two demonstrations of three one-hot states, gamma = 0.5")
def fe_hand(student):
    expect_feature_expectations(
        student,
        DEMOS3,
        PHI3,
        0.5,
        "feature_expectations(trajectories=[[0, 1, 2], [2, 2, 2]], features=eye(3), gamma=0.5)",
    )


@check("q1", "the expert's demonstrations on a 5 x 5 terrain (6 features, gamma = 0.9)")
def fe_terrain(student):
    p = irl.terrain_expert(5, 0.9, n_demos=4, horizon=12, seed=1)
    expect_feature_expectations(
        student,
        p.demos,
        p.features,
        0.9,
        "feature_expectations(4 demonstrations of 12 states of terrain_expert(5, 0.9, seed=1), its features, gamma=0.9)",
    )


# ---------------------------------------------------------------- q2 projection_step

PROJ_HINT = (
    "project mu_E onto the LINE through mu_bar and mu: mu_bar + [(mu - mu_bar).(mu_E - mu_bar) / "
    "(mu - mu_bar).(mu - mu_bar)] (mu - mu_bar); the step starts at mu_bar and goes towards mu"
)


def expect_projection(student, mu_bar, mu, mu_expert, call, hint=PROJ_HINT):
    got = student.projection_step(mu_bar, mu, mu_expert)
    expect_array(got, projection_step(mu_bar, mu, mu_expert), call=call, hint=hint)


@check("q2", "from (1, 0) towards (0, 1), the expert at (1, 1): the middle (0.5, 0.5)")
def proj_hand(student):
    expect_projection(
        student,
        np.array([1.0, 0.0]),
        np.array([0.0, 1.0]),
        np.array([1.0, 1.0]),
        "projection_step(mu_bar=[1, 0], mu=[0, 1], mu_expert=[1, 1])",
    )


@check("q2", "three features, the projection lies between mu_bar and mu")
def proj_three(student):
    mu_bar, mu, mu_expert = np.array([0.5, 2.0, -1.0]), np.array([1.5, 0.0, 1.0]), np.array([2.0, 2.0, 2.0])
    expect_projection(
        student, mu_bar, mu, mu_expert, "projection_step(mu_bar=[0.5, 2, -1], mu=[1.5, 0, 1], mu_expert=[2, 2, 2])"
    )


# ---------------------------------------------------------------- q3 soft_value_iteration

CHAIN_NEXT = np.array([[0, 1], [0, 2], [1, 2]])  # 3 states on a line; action 0 steps left, action 1 right
CHAIN_REWARD = np.array([0.0, 1.0, 2.0])
SVI_HINT = (
    "start with V_{T-1}(s) = r(s); for t = T-2 down to 0: Q_t(s, a) = r(s) + V_{t+1}(next(s, a)), "
    "V_t(s) = log sum_a exp Q_t(s, a) (a soft maximum, not max), policies[t] = exp(Q_t - V_t): T - 1 of them"
)


def expect_soft_values(student, next_state, reward, horizon, call, hint=SVI_HINT, atol=1e-10):
    got = student.soft_value_iteration(next_state, reward, horizon)
    expect_array(got, soft_value_iteration(next_state, reward, horizon), atol=atol, call=call, hint=hint)


@check("q3", "a chain of 3 states, rewards (0, 1, 2), horizon 3")
def svi_chain(student):
    expect_soft_values(
        student,
        CHAIN_NEXT,
        CHAIN_REWARD,
        3,
        "soft_value_iteration(next_state=[[0, 1], [0, 2], [1, 2]], reward=[0, 1, 2], horizon=3)",
    )


@check("q3", "a 3 x 3 terrain grid, a reward per cell, horizon 6 (shape (5, 9, 4))")
def svi_grid(student):
    next_state = grid_transitions(3)
    reward = np.array([-1.0, -2.0, 0.0, -0.5, -3.0, -1.0, 0.0, -1.0, 2.0])
    expect_soft_values(
        student,
        next_state,
        reward,
        6,
        f"soft_value_iteration(grid_transitions(3), reward={reward.tolist()}, horizon=6)",
    )


# ---------------------------------------------------------------- q4 state_visitation

SV_HINT = (
    "D_0 = start; D_{t+1}(s') = sum over s and a with next(s, a) = s' of D_t(s) policies[t][s, a] (every state "
    "hands its probability on along each action, weighted by the policy); T - 1 policies give T rows"
)


def expect_visitation(student, next_state, policies, start, call, hint=SV_HINT):
    got = student.state_visitation(next_state, policies, start)
    expect_array(got, state_visitation(next_state, policies, start), atol=1e-12, call=call, hint=hint)


@check("q4", "the chain of 3 states from state 0, two steps of a fixed policy")
def sv_chain(student):
    policies = np.array([[[0.25, 0.75], [0.5, 0.5], [0.1, 0.9]]] * 2)
    expect_visitation(
        student,
        CHAIN_NEXT,
        policies,
        np.array([1.0, 0.0, 0.0]),
        "state_visitation(next_state=[[0, 1], [0, 2], [1, 2]], policies=2 x [[0.25, 0.75], [0.5, 0.5], [0.1, 0.9]], "
        "start=[1, 0, 0])",
    )


@check("q4", "a 3 x 3 grid, the MaxEnt policies of a reward, from a uniform start")
def sv_grid(student):
    next_state = grid_transitions(3)
    policies = soft_value_iteration(next_state, np.arange(9.0) / 4, 5)
    expect_visitation(
        student,
        next_state,
        policies,
        np.full(9, 1 / 9),
        "state_visitation(grid_transitions(3), the 4 MaxEnt policies of reward arange(9)/4, start uniform)",
    )


# ---------------------------------------------------------------- q5 learning: apprenticeship by projection

APPRENTICE_SIZE, APPRENTICE_DEMOS, APPRENTICE_HORIZON, APPRENTICE_GAMMA = 8, 10, 300, 0.99
APPRENTICE_EPSILON, APPRENTICE_MAX_ITER = 1e-3, 100
APPRENTICE_SEEDS = (0, 1, 2, 3, 4)
VALUE_SHARE = 0.99  # the selected mixture's value >= this share of the expert's
HULL_TOL = 1e-2  # the learned policies' exact feature expectations span mu_E to within this distance
# The reference (rlcourse validate; tests/test_ex8.py measures it): every seed 0-19 converges, in 6-29 of the 100
# iterations, to a hull distance below 1e-12 and a value share of 1.0000; wrong projections (onto mu, the step's sign
# reversed, mu_bar kept) never converge and reach shares of 0.95-0.999.


def apprenticeship_run(seed, feature_expectations_fn=None, projection_step_fn=None) -> dict:
    """One run of the projection method on ``terrain_expert(8, seed=seed)`` with the given pieces (None: the
    library's); the statistics come from the learned policies' exact feature expectations, computed here."""
    p = irl.terrain_expert(APPRENTICE_SIZE, APPRENTICE_GAMMA, APPRENTICE_DEMOS, APPRENTICE_HORIZON, seed=seed)
    result = irl.apprenticeship_learning(
        p.next_state,
        p.features,
        p.demos,
        APPRENTICE_GAMMA,
        epsilon=APPRENTICE_EPSILON,
        max_iter=APPRENTICE_MAX_ITER,
        seed=seed,
        feature_expectations=feature_expectations_fn,
        projection_step=projection_step_fn,
    )
    start = irl.start_distribution(p.demos, len(p.features))
    mus = np.array(
        [
            irl.policy_feature_expectations(p.next_state, pi, p.features, start, APPRENTICE_GAMMA, APPRENTICE_HORIZON)
            for pi in result.policies
        ]
    )
    mu_expert = feature_expectations(p.demos, p.features, APPRENTICE_GAMMA)
    nearest = irl.min_norm_point(mus, mu_expert) @ mus
    values = mus @ irl.EXPERT_WEIGHTS
    return {
        "converged": bool(result.margins[-1] <= APPRENTICE_EPSILON),
        "iterations": len(result.margins),
        "hull_distance": float(np.linalg.norm(nearest - mu_expert)),
        "value_share": float(result.mixture @ values / (mu_expert @ irl.EXPERT_WEIGHTS)),
    }


@check("q5", "the projection method with your pieces matches the expert (5 terrains)")
def apprentice_learns(student):
    base = (
        f"apprenticeship_learning (projection) with your feature_expectations and projection_step on "
        f"terrain_expert({APPRENTICE_SIZE}, gamma={APPRENTICE_GAMMA}, {APPRENTICE_DEMOS} demonstrations of "
        f"{APPRENTICE_HORIZON} states, seed=s), epsilon={APPRENTICE_EPSILON:g}"
    )
    for seed in APPRENTICE_SEEDS:
        call = f"{base}, seed {seed}"
        try:
            got = apprenticeship_run(
                seed,
                verified("feature_expectations", student.feature_expectations, feature_expectations, call=call,
                         hint="mu = (1/m) sum_i sum_t gamma^t phi(s_t^(i)) (check q1)"),
                verified("projection_step", student.projection_step, projection_step, call=call,
                         hint="the point of the line through mu_bar and mu nearest to mu_E (check q2)"),
            )  # fmt: skip
        except BAD_ANSWER as err:
            expect(
                False,
                f"the loop could not go on with your functions' values ({type(err).__name__}: {str(err):.150})",
                call=call,
                hint="both functions return a float array of shape (k,) (k = 6 features here); check q1 and q2",
            )
        expect(
            got["converged"],
            f"t = ||mu_E - mu_bar|| did not fall to epsilon = {APPRENTICE_EPSILON:g} in {APPRENTICE_MAX_ITER} "
            "iterations (the library's pieces need at most 29 on these terrains)",
            call=call,
            hint="the projection must move mu_bar TOWARDS mu_E along the line through mu_bar and mu (check q2)",
        )
        expect(
            got["hull_distance"] <= HULL_TOL,
            f"your loop stopped, but the learned policies' exact feature expectations are {got['hull_distance']:.3g} "
            f"from mu_E (needed: <= {HULL_TOL:g}): the distances your functions reported are not the real ones",
            call=call,
            hint="feature_expectations must be the discounted average of q1 (check q1); projection_step must not "
            "return mu_E itself",
        )
        expect(
            got["value_share"] >= VALUE_SHARE,
            f"the selected mixture's value under the expert's reward is {got['value_share']:.4f} of the expert's "
            f"(needed: >= {VALUE_SHARE})",
            call=call,
            hint="check q1 and q2",
        )


# ---------------------------------------------------------------- q6 learning: MaxEnt IRL

MAXENT_SIZE, MAXENT_DEMOS, MAXENT_HORIZON = 8, 30, 30
MAXENT_LEARNING_RATE, MAXENT_ITERATIONS = 10.0, 300
MAXENT_SEEDS = (0, 1, 2)
AGREEMENT = 0.95  # the recovered policy takes one of the expert's optimal actions in >= this share of its states
# The reference (tests/test_ex8.py): agreement 0.98, 0.978, 1.0 on seeds 0-2, and >= 0.953 on every seed 0-19.


def maxent_run(seed, soft_value_iteration_fn=None, state_visitation_fn=None) -> dict:
    """MaxEnt IRL on ``terrain_expert(8, seed=seed)``'s demonstrations with the given passes (None: the library's),
    and the agreement of the recovered policy with the expert's optimal actions on the states the expert visits."""
    p = irl.terrain_expert(MAXENT_SIZE, 0.99, MAXENT_DEMOS, MAXENT_HORIZON, seed=seed)
    with np.errstate(all="ignore"):
        result = maxent.maxent_irl(
            p.next_state,
            p.features,
            p.demos,
            learning_rate=MAXENT_LEARNING_RATE,
            n_iter=MAXENT_ITERATIONS,
            soft_value_iteration=soft_value_iteration_fn,
            state_visitation=state_visitation_fn,
        )
    visited = np.setdiff1d(np.unique(p.demos), [MAXENT_SIZE**2 - 1])  # the goal's action does not matter
    return {"agreement": irl.policy_agreement(result.policy, p.q_expert, visited), "theta": result.theta}


@check("q6", "MaxEnt IRL with your passes recovers the expert's behaviour (3 terrains)")
def maxent_learns(student):
    base = (
        f"maxent_irl with your soft_value_iteration and state_visitation on terrain_expert({MAXENT_SIZE}, "
        f"{MAXENT_DEMOS} demonstrations of {MAXENT_HORIZON} states, seed=s), learning rate {MAXENT_LEARNING_RATE:g}, "
        f"{MAXENT_ITERATIONS} iterations"
    )
    for seed in MAXENT_SEEDS:
        call = f"{base}, seed {seed}"
        try:
            got = maxent_run(
                seed,
                verified("soft_value_iteration", student.soft_value_iteration, soft_value_iteration, call=call,
                         hint="the backward pass with log-sum-exp, V_{T-1} = r (check q3)"),
                verified("state_visitation", student.state_visitation, state_visitation, call=call,
                         hint="D_{t+1}(s') = sum_{s,a} D_t(s) pi_t(a|s) [next(s, a) = s'] (check q4)"),
            )  # fmt: skip
        except BAD_ANSWER as err:
            expect(
                False,
                f"the gradient ascent could not go on with your functions' values ({type(err).__name__}: "
                f"{str(err):.150})",
                call=call,
                hint="soft_value_iteration returns (T - 1, S, A), state_visitation (T, S), finite numbers; "
                "check q3 and q4",
            )
        expect(
            got["agreement"] >= AGREEMENT,
            f"the recovered policy (argmax of your policies[0] for the learned reward) takes an optimal action of "
            f"the expert in {got['agreement']:.1%} of the states it visits (needed: >= {AGREEMENT:.0%})",
            call=call,
            hint="the gradient is the expert's feature counts minus the expected ones, sum_t D_t phi: both passes "
            "must be right (check q3 and q4)",
        )


# ---------------------------------------------------------------- q7 lqr_backward

LQR_HINT = (
    "backwards from t = T-1 with V = 0, v = 0: Q = C_t + F_t^T V F_t, q = c_t + F_t^T (V f_t + v) (only for "
    "t < T-1); K_t = -Q_uu^-1 Q_ux, k_t = -Q_uu^-1 q_u; then V = Q_xx + Q_xu K_t, v = q_x + Q_xu k_t"
)


def lqr_problem(seed, T, dx, du, cross=True):
    """A random LQR problem: time-varying dynamics (T - 1, dx, dx + du), offsets, positive definite costs."""
    rng = np.random.default_rng(seed)
    n = dx + du
    F = np.concatenate([np.eye(dx) + 0.3 * rng.normal(size=(T - 1, dx, dx)), rng.normal(size=(T - 1, dx, du))], 2)
    f = 0.5 * rng.normal(size=(T - 1, dx))
    A = rng.normal(size=(T, n, n))
    C = A @ np.transpose(A, (0, 2, 1)) / n + np.eye(n)
    if not cross:
        C[:, :dx, dx:] = C[:, dx:, :dx] = 0.0
    return F, f, C, rng.normal(size=(T, n))


def expect_lqr(student, F, f, C, c, call, hint=LQR_HINT):
    got = student.lqr_backward(F, f, C, c)
    expect(
        isinstance(got, tuple) and len(got) == 3,
        f"expected a tuple (K, k, Q_uu), got {type(got).__name__}",
        call=call,
        hint="return K (T, du, dx), k (T, du) and Q_uu (T, du, du) as a tuple",
    )
    for name, g, w in zip(("K", "k", "Q_uu"), got, lqr_backward(F, f, C, c)):
        expect_array(g, w, atol=1e-9, rtol=1e-7, call=f"{call}: {name}", hint=hint)


@check("q7", "x' = x + u + 1 with cost (x^2 + u^2)/2, three steps: K = (-0.6, -0.5, 0), k = (-0.8, -0.5, 0)")
def lqr_hand(student):
    F, f = np.ones((2, 1, 2)), np.ones((2, 1))
    C, c = np.tile(np.eye(2), (3, 1, 1)), np.zeros((3, 2))
    expect_lqr(student, F, f, C, c, "lqr_backward(F=[[[1, 1]]] * 2, f=[[1]] * 2, C=[I, I, I] (2 x 2), c=0)")


@check("q7", "a random problem: 3 states, 2 torques, 4 steps, offsets f and linear costs c")
def lqr_random(student):
    F, f, C, c = lqr_problem(7, 4, 3, 2, cross=False)
    expect_lqr(student, F, f, C, c, "lqr_backward on lqr_problem(seed=7, T=4, dx=3, du=2) (no x-u cost terms)")


# ---------------------------------------------------------------- q8 feature_points

FP_HINT = (
    "per map c of each image b: s = softmax of alpha * a over ALL its H x W pixels (subtract the map's maximum "
    "before exp), then x = sum s * x_j with x_j = linspace(-1, 1, W) along the columns, y likewise with "
    "linspace(-1, 1, H) along the rows; return (B, C, 2) with x first"
)


def reference_feature_points(activations, alpha):
    import torch  # only here: the other questions do not pay for torch's import

    from rlcourse.arm.policies import feature_points

    with torch.no_grad():
        return feature_points(torch.from_numpy(alpha * np.asarray(activations, dtype=np.float64))).numpy()


def expect_feature_points(student, activations, alpha, call, hint=FP_HINT):
    got = student.feature_points(activations, alpha)
    expect_array(got, reference_feature_points(activations, alpha), atol=1e-10, call=call, hint=hint)


@check("q8", "one 3 x 3 map with a single bright pixel (row 0, column 2), alpha = 2: near (x, y) = (1, -1)")
def fp_hand(student):
    a = np.zeros((1, 1, 3, 3))
    a[0, 0, 0, 2] = 2.5
    expect_feature_points(
        student, a, 2.0, "feature_points(a of shape (1, 1, 3, 3), zero but a[0, 0, 0, 2] = 2.5, alpha=2)"
    )


@check("q8", "2 images x 3 random maps of 4 x 4, alpha = 2")
def fp_random(student):
    a = np.random.default_rng(3).normal(size=(2, 3, 4, 4))
    expect_feature_points(student, a, 2.0, "feature_points(default_rng(3).normal(size=(2, 3, 4, 4)), alpha=2)")
