"""Public checks of ex2 (shipped to students). The references run here, in the checker's process."""

import numpy as np

from rlcourse.grading.checks import check, expect, expect_array, expect_close
from rlcourse.grading.harness_ex2 import asplit_sampled, batch_loss_gradient, loss_gradients, tabular_limit
from rlcourse.semi_gradient.asplit import ASplitEnv, fixed_points
from rlcourse.semi_gradient.gradients import full_gradient, semi_gradient, td_error
from rlcourse.studentlib import InstructorOnly

N_ACTIONS, J = 3, 5
TORCH_TOL = dict(atol=1e-6, rtol=1e-5)  # float32 arithmetic inside the student's loss is acceptable


def _transition(seed, action=0, action_next=2, terminated=False, gamma=0.9):
    """(weights, phi, a, r, phi', a', terminated, gamma) with random weights and RBF-like features in [0, 1)."""
    rng = np.random.default_rng(seed)
    return (
        rng.normal(size=(N_ACTIONS, J)),
        rng.random(J),
        action,
        float(rng.normal()),
        rng.random(J),
        action_next,
        terminated,
        gamma,
    )


def _describe(args):
    _, _, a, r, _, a_next, done, gamma = args
    return f"weights (3, 5), a={a}, r={r:.3f}, a'={a_next}, terminated={done}, gamma={gamma}"


# ---------------------------------------------------------------- q1 td_error


@check("q1", "a non-terminal step")
def delta_step(student):
    args = _transition(20)
    expect_close(
        student.td_error(*args),
        td_error(*args),
        call=_describe(args),
        hint="delta = r + gamma * Q(s', a') - Q(s, a) with Q(s, a) = weights[a] @ phi, and a' the next "
        "action given (not the greedy one)",
    )


@check("q1", "a terminal step")
def delta_terminal(student):
    args = _transition(21, terminated=True)
    expect_close(
        student.td_error(*args),
        td_error(*args),
        call=_describe(args),
        hint="at a terminal transition the target is r alone: do not add gamma * Q(s', a')",
    )


# ---------------------------------------------------------------- q2 semi_gradient


@check("q2", "a != a': only row a")
def semi_other_action(student):
    args = _transition(22, action=0, action_next=2)
    expect_array(
        student.semi_gradient(*args),
        semi_gradient(*args),
        call=_describe(args),
        hint="the semi-gradient of E = 1/2 delta^2 is -delta * phi(s) in row a and 0 elsewhere "
        "(the sign: d delta / dw_a = -phi(s)); the target's row a' is not differentiated",
    )


@check("q2", "a = a': the target is held fixed", weight=2)
def semi_same_action(student):
    args = _transition(23, action=1, action_next=1)
    expect_array(
        student.semi_gradient(*args),
        semi_gradient(*args),
        call=_describe(args),
        hint="with a = a' the target gamma Q(s', a') shares the row of a, but the semi-gradient ignores "
        "its dependence on w: no gamma * delta * phi(s') term",
    )


@check("q2", "a terminal step")
def semi_terminal(student):
    args = _transition(24, action=2, action_next=0, terminated=True)
    expect_array(
        student.semi_gradient(*args),
        semi_gradient(*args),
        call=_describe(args),
        hint="at a terminal step delta = r - Q(s, a): nothing is bootstrapped from phi_next",
    )


# ---------------------------------------------------------------- q3 full_gradient


@check("q3", "a != a': rows a and a'")
def full_other_action(student):
    args = _transition(25, action=0, action_next=2)
    expect_array(
        student.full_gradient(*args),
        full_gradient(*args),
        call=_describe(args),
        hint="row a gets -delta * phi(s), row a' gets +gamma * delta * phi(s') (keep the gamma)",
    )


@check("q3", "a = a': both terms in the same row", weight=2)
def full_same_action(student):
    args = _transition(26, action=1, action_next=1)
    expect_array(
        student.full_gradient(*args),
        full_gradient(*args),
        call=_describe(args),
        hint="with a = a' the row gets delta * (gamma * phi(s') - phi(s)): add the target term to the "
        "row (+=), do not overwrite it",
    )


@check("q3", "a terminal step: no target term")
def full_terminal(student):
    args = _transition(27, action=1, action_next=1, terminated=True)
    expect_array(
        student.full_gradient(*args),
        full_gradient(*args),
        call=_describe(args),
        hint="a terminal state has no value to differentiate: the full gradient equals the semi-gradient",
    )


# ---------------------------------------------------------------- q4 semi_gradient_loss


def _loss(student, args):
    return loss_gradients(student, *args)  # the loss's raw outputs there, its derivatives taken here


_AUTOGRAD_HINT = (
    "detach the target's Q-value (q_next.detach()), not the prediction q_sa, and write "
    "E = 0.5 * (r + gamma * Q(s', a') - Q(s, a))**2 (mean over a batch)"
)


@check("q4", "autograd gives the semi-gradient, a != a'")
def loss_other_action(student):
    args = _transition(28, action=0, action_next=2)
    expect_array(
        _loss(student, args)["autograd"],
        semi_gradient(*args),
        call=_describe(args) + ", loss.backward()",
        hint=_AUTOGRAD_HINT,
        **TORCH_TOL,
    )


@check("q4", "autograd gives the semi-gradient, a = a'")
def loss_same_action(student):
    args = _transition(29, action=2, action_next=2)
    expect_array(
        _loss(student, args)["autograd"],
        semi_gradient(*args),
        call=_describe(args) + ", loss.backward()",
        hint="without .detach() on Q(s', a') autograd returns the full gradient: " + _AUTOGRAD_HINT,
        **TORCH_TOL,
    )


@check("q4", "the loss is 1/2 delta^2; a terminal step")
def loss_terminal(student):
    args = _transition(30, action=1, action_next=0, terminated=True)
    got = _loss(student, args)
    expect_close(
        got["value"],
        0.5 * td_error(*args) ** 2,
        call=_describe(args),
        hint="at a terminal step the loss is 1/2 (r - Q(s, a))^2: no bootstrap term",
        **TORCH_TOL,
    )
    expect_array(
        got["autograd"],
        semi_gradient(*args),
        call=_describe(args) + ", loss.backward()",
        hint=_AUTOGRAD_HINT,
        **TORCH_TOL,
    )


@check("q4", "without StopGradient the same loss gives the full gradient")
def loss_without_stop_gradient(student):
    args = _transition(31, action=1, action_next=1)
    expect_array(
        _loss(student, args)["without_stop_gradient"],
        full_gradient(*args),
        call=_describe(args) + ", the loss's value differentiated in Q(s, a) and Q(s', a')",
        hint="the loss must be 0.5 * (r + gamma * Q(s', a') - Q(s, a))**2 itself; .detach() changes only "
        "what autograd sees, not the value",
        **TORCH_TOL,
    )


@check("q4", "a batch of transitions: the mean loss")
def loss_batch(student):
    rng = np.random.default_rng(32)
    n = 6
    weights, phi, phi_next = rng.normal(size=(N_ACTIONS, J)), rng.random((n, J)), rng.random((n, J))
    actions, actions_next = rng.integers(N_ACTIONS, size=n), rng.integers(N_ACTIONS, size=n)
    rewards, done = rng.normal(size=n), np.zeros(n, dtype=bool)
    got = batch_loss_gradient(student, weights, phi, actions, rewards, phi_next, actions_next, done, 0.9)
    expected = np.mean(
        [
            semi_gradient(weights, phi[i], actions[i], rewards[i], phi_next[i], actions_next[i], False, 0.9)
            for i in range(n)
        ],
        axis=0,
    )
    expect_array(
        got["autograd"],
        expected,
        call="6 transitions, q_sa and q_next of shape (6,), no terminal step",
        hint="average the squared errors over the batch (torch.mean), as in DQN",
        **TORCH_TOL,
    )


# ---------------------------------------------------------------- q5 the tabular limit


# The theorem has two halves, one per gradient; its points need both (a right semi-gradient with a constant full
# gradient shows no difference, so it earns nothing).
@check("q5", "in the tabular limit the semi-gradient is SARSA and the full gradient is not", weight=2)
def limit_theorem(student):
    got = tabular_limit(student, seed=0)  # the gaps are computed here, from your gradients
    expect(
        got.semi[-1] <= 1e-9,
        f"the semi-gradient step should match tabular SARSA to 1e-9 at width {got.widths[-1]:g}, but the "
        f"Q-tables differ by up to {got.semi[-1]:.3g}",
        call="tabular_limit_gaps(semi_gradient_fn=semi_gradient, full_gradient_fn=full_gradient), 10 states, "
        "200 transitions, seed 0",
        hint="if q2 passes this passes: check the sign (-delta phi(s)) and the terminal steps",
    )
    expected = got.full_limit  # alpha gamma max|delta| of the transitions: it does not depend on the gradients
    expect(
        bool(np.isfinite(got.full[-1])) and abs(got.full[-1] - expected) <= 1e-6,
        f"at width {got.widths[-1]:g} the full-gradient step should differ from SARSA by alpha gamma max|delta| "
        f"= {expected:.6g}, it differs by {got.full[-1]:.6g}",
        call="tabular_limit_gaps(...), 10 states, 200 transitions, alpha 0.5, gamma 0.9, seed 0",
        hint="the full gradient also moves Q(s', a') by -alpha gamma delta; check q3's target term",
    )


# ---------------------------------------------------------------- q6 A-split

_ASPLIT = {kind: np.round(v, 9) + 0.0 for kind, v in fixed_points(ASplitEnv()).items()}  # -1e-17 -> 0


def _expect_bc(got, kind, call, hint):
    want = _ASPLIT[kind][1:]
    got = np.asarray(got, dtype=float)
    expect(
        got.shape == (3,) and bool(np.all(np.abs(got[1:] - want) <= 0.02)),
        f"expected v(B), v(C) = {want[0]:.3g}, {want[1]:.3g} (within 0.02), got v(A), v(B), v(C) = "
        f"{np.round(got, 4).tolist()}",
        call=call,
        hint=hint,
    )


# Like q5, the example contrasts the two gradients: its points need both fixed points.
@check("q6", "semi-gradient TD finds the true values B = 1, C = 0, the full gradient B = 3/4, C = 1/4", weight=2)
def asplit_both(student):
    got = asplit_sampled(student, episodes=5000, alpha=0.02, seed=0)  # the environment and TD(0) run here
    _expect_bc(
        got["semi_gradient"],
        "semi",
        "run_td(A-split, your semi_gradient), 5000 episodes, alpha 0.02, seed 0, mean of 2nd half",
        "semi-gradient TD(0) must converge to v(B) = 1, v(C) = 0; if it drifts to 3/4, 1/4 your semi-gradient "
        "differentiates the target (here a = a' always)",
    )
    _expect_bc(
        got["full_gradient"],
        "full",
        "run_td(A-split, your full_gradient), 5000 episodes, alpha 0.02, seed 0, mean of 2nd half",
        "the naive residual gradient descends E[delta^2] and lands at 3/4, 1/4; with a = a' the target term "
        "must be added to the same row",
    )


# ---------------------------------------------------------------- q7 quiz

QUIZ_QUESTIONS = [str(k) for k in range(1, 8)]


# One letter for every question is no answer (no letter is the key of every question): it fails the format too,
# so that a constant answer earns nothing here either; the hidden checks count the right answers.
@check("q7", "answers are given in the right format (they earn points only when graded, with the hidden key)")
def quiz_format(student):
    got = student.quiz_answers()
    expect(
        isinstance(got, dict) and sorted(got) == QUIZ_QUESTIONS,
        f"expected a dict with the keys {QUIZ_QUESTIONS}, got {got!r}",
        call="quiz_answers()",
        hint='return e.g. {"1": "a", "2": "d", ...}, keys as strings',
    )
    bad = {k: v for k, v in got.items() if not (isinstance(v, str) and v.strip().lower() in ("a", "b", "c", "d"))}
    expect(not bad, f"every answer must be one of the letters a, b, c, d; not {bad}", call="quiz_answers()")
    letters = {v.strip().lower() for v in got.values()}
    expect(
        len(letters) > 1,
        f"the same letter {letters.pop()!r} for every question is not an answer to the quiz",
        call="quiz_answers()",
        hint="answer each question on its own",
    )
    raise InstructorOnly("format ok; graded with the hidden key")  # a well-formed answer earns nothing by itself
