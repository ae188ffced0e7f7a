"""Hidden checks of ex2 (instructor only: never shipped, reported to students by name, verdict and hint only)."""

import numpy as np

from rlcourse.grading.checks import check, expect, expect_array, expect_close, public_checks
from rlcourse.grading.harness_ex2 import asplit_expected, batch_loss_gradient, loss_gradients, tabular_limit
from rlcourse.semi_gradient.asplit import APresplitEnv, fixed_points
from rlcourse.semi_gradient.gradients import full_gradient, semi_gradient, td_error
from rlcourse.semi_gradient.tabular_limit import tabular_limit_gaps

_public = public_checks()  # the public module's helpers
F32_TOL = _public.TORCH_TOL


def _random_transitions(seed, n=8, n_actions=4, n_features=7):
    """Random transitions: every second one with a' = a, one with phi' = phi (s' = s), one terminal."""
    rng = np.random.default_rng(seed)
    found = []
    for k in range(n):
        weights = rng.normal(size=(n_actions, n_features))
        phi = rng.random(n_features)
        phi_next = phi.copy() if k == 3 else rng.random(n_features)
        a = int(rng.integers(n_actions))
        a_next = a if k % 2 == 0 else int((a + 1 + rng.integers(n_actions - 1)) % n_actions)
        found.append(
            (weights, phi, a, float(rng.normal()), phi_next, a_next, bool(k == n - 1), float(rng.uniform(0.5, 1.0)))
        )
    return found


def _call_text(k, args):
    return f"random transition {k} (a={args[2]}, a'={args[5]}, terminated={args[6]}, gamma={args[7]:.3f})"


@check("q1", "random transitions, four actions")
def hidden_delta_random(student):
    for k, args in enumerate(_random_transitions(200)):
        expect_close(student.td_error(*args), td_error(*args), call=_call_text(k, args))


@check("q2", "random transitions, four actions")
def hidden_semi_random(student):
    for k, args in enumerate(_random_transitions(201)):
        expect_array(student.semi_gradient(*args), semi_gradient(*args), call=_call_text(k, args))


@check("q3", "random transitions, four actions, s' = s once")
def hidden_full_random(student):
    for k, args in enumerate(_random_transitions(202)):
        expect_array(student.full_gradient(*args), full_gradient(*args), call=_call_text(k, args))


@check("q4", "random transitions: autograd is the semi-gradient, the value is 1/2 delta^2")
def hidden_loss_random(student):
    for k, args in enumerate(_random_transitions(203)):
        got = loss_gradients(student, *args)
        expect_close(got["value"], 0.5 * td_error(*args) ** 2, call=_call_text(k, args), **F32_TOL)
        expect_array(got["autograd"], semi_gradient(*args), call=_call_text(k, args) + ", loss.backward()", **F32_TOL)
        expect_array(
            got["without_stop_gradient"],
            full_gradient(*args),
            call=_call_text(k, args) + ", the loss's value differentiated in both Q-values",
            **F32_TOL,
        )


@check("q4", "a batch with terminal transitions")
def hidden_loss_batch_terminal(student):
    rng = np.random.default_rng(204)
    n, n_actions, n_features, gamma = 9, 3, 4, 0.95
    weights, phi, phi_next = (
        rng.normal(size=(n_actions, n_features)),
        rng.random((n, n_features)),
        rng.random((n, n_features)),
    )
    actions, actions_next = rng.integers(n_actions, size=n), rng.integers(n_actions, size=n)
    rewards, done = rng.normal(size=n), np.arange(n) % 3 == 0
    got = batch_loss_gradient(student, weights, phi, actions, rewards, phi_next, actions_next, done, gamma)
    per = [
        (weights, phi[i], int(actions[i]), float(rewards[i]), phi_next[i], int(actions_next[i]), bool(done[i]), gamma)
        for i in range(n)
    ]
    expect_close(
        got["value"],
        float(np.mean([0.5 * td_error(*t) ** 2 for t in per])),
        call="9 transitions, every third terminal (terminated a bool tensor)",
        **F32_TOL,
    )
    expect_array(
        got["autograd"],
        np.mean([semi_gradient(*t) for t in per], axis=0),
        call="9 transitions, every third terminal, loss.backward()",
        **F32_TOL,
    )


@check("q5", "another chain: 8 states, 3 actions, gamma 0.8; rows a = a' and a != a'")
def hidden_limit_other_chain(student):
    kwargs = dict(n_states=8, n_actions=3, n_transitions=150, alpha=0.3, gamma=0.8, p_terminal=0.2, seed=7)
    got = tabular_limit(student, **kwargs)
    ref = tabular_limit_gaps(**kwargs)
    call = "tabular_limit_gaps(n_states=8, n_actions=3, alpha=0.3, gamma=0.8, p_terminal=0.2, seed=7)"
    expect(got.semi[-1] <= 1e-9, f"semi-gradient gap at the smallest width {got.semi[-1]:.3g} > 1e-9", call=call)
    expect_array(got.full, ref.full, call=call + ": full-gradient gap at every width")
    expect_array(got.full_row_same, ref.full_row_same, call=call + ": full-gradient gap in row a when a = a'")
    expect(
        got.full_row_other[-1] <= 1e-9,
        "in row a, for a != a', the full gradient should agree with SARSA at "
        f"the smallest width; gap {got.full_row_other[-1]:.3g}",
        call=call,
    )


@check("q6", "noise-free expected updates: semi -> 1, 0 and full -> 3/4, 1/4")
def hidden_asplit_expected(student):
    got = asplit_expected(student)
    for kind in ("semi", "full"):
        _public._expect_bc(
            got[f"{kind}_gradient"],
            kind,
            f"expected updates on A-split with your {kind}_gradient, 300 sweeps, alpha 0.5",
            hint="",
        )


@check("q6", "A-presplit (deterministic): both gradients find the true values")
def hidden_presplit(student):
    truth = fixed_points(APresplitEnv(aliased=False))["semi"]  # v(A1), v(A2), v(B), v(C) = 1, 0, 1, 0
    values = asplit_expected(student, sweeps=300, alpha=0.5, presplit=True)
    for kind in ("semi", "full"):
        got = values[f"{kind}_gradient"]
        expect(
            got.shape == truth.shape and bool(np.all(np.abs(got - truth) <= 0.02)),
            f"expected v(A1), v(A2), v(B), v(C) = {np.round(truth, 3).tolist()}, got {np.round(got, 4).tolist()}",
            call=f"expected updates on the tabular A-presplit with your {kind}_gradient",
        )


_KEY = dict(zip("1234567", "cbadbcd"))


def _quiz_right(student) -> list[str]:
    """The quiz questions answered right (the feedback gives their number only: naming them gives the key away)."""
    got = student.quiz_answers()
    given = {k: v.strip().lower() for k, v in got.items() if isinstance(v, str)} if isinstance(got, dict) else {}
    return [k for k in _KEY if given.get(k) == _KEY[k]]


# A quiz pays for the right answers beyond the two that one letter given to every question gets (the key uses
# no letter more than twice), a fifth each; the format check (public.py) counts neither way: guessing one letter
# earns 0.
_FREE = max(list(_KEY.values()).count(letter) for letter in "abcd")


def _quiz_level(level):
    def item(student):
        right = _quiz_right(student)
        expect(len(right) >= level, f"{len(right)} of {len(_KEY)} quiz answers are right", call="quiz_answers()")

    return item


for _level in range(_FREE + 1, len(_KEY) + 1):
    check("q7", f"at least {_level} of {len(_KEY)} quiz answers right")(_quiz_level(_level))
