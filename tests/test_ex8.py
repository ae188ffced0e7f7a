"""ex8's hooks in the apprenticeship library and its learning checks' reference margins, beyond `rlcourse validate ex8`.

The projection method and MaxEnt IRL take replacement pieces (``feature_expectations=``, ``projection_step=``,
``soft_value_iteration=``, ``state_visitation=``): the learning checks q5 and q6 pass a student's, called over the
wire. With the library's own pieces passed in, the loops must learn what they learn by default; a malformed answer
must stop them with a ValueError that says what came back (the checks turn it into a message); and the reference
must pass each check with the margins its comments quote, over more seeds than the check uses.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import public_checks

from rlcourse.apprenticeship import irl, maxent


def _public():
    return public_checks("ex8")


def _problem(size=8, n_demos=10, horizon=300, seed=0):
    return irl.terrain_expert(size, 0.99, n_demos, horizon, seed=seed)


def test_apprenticeship_with_the_librarys_pieces_passed_in_learns_the_same_policies():
    p = _problem()
    default = irl.apprenticeship_learning(p.next_state, p.features, p.demos, 0.99, seed=0)
    calls = {"feature_expectations": 0, "projection_step": 0}

    def counted(name, fn):
        def wrapper(*args):
            calls[name] += 1
            return fn(*args)

        return wrapper

    hooked = irl.apprenticeship_learning(
        p.next_state,
        p.features,
        p.demos,
        0.99,
        seed=0,
        feature_expectations=counted("feature_expectations", irl.feature_expectations),
        projection_step=counted("projection_step", irl.projection_step),
    )
    assert all(np.array_equal(a, b) for a, b in zip(default.policies, hooked.policies))
    assert len(default.policies) == len(hooked.policies)
    # the μ of each policy from its paths out of the demonstrations' starts is its exact μ
    assert np.allclose(default.mus, hooked.mus, atol=1e-10)
    assert np.allclose(default.margins, hooked.margins, atol=1e-10)
    assert np.allclose(default.mixture, hooked.mixture, atol=1e-8)
    # μ_E once and one μ per policy; one projection per iteration after the first
    assert calls["feature_expectations"] == 1 + len(hooked.policies)
    assert calls["projection_step"] == len(hooked.margins) - 1


@pytest.mark.parametrize(
    "hook, answer",
    [
        ("feature_expectations", lambda *args: np.zeros(5)),
        ("feature_expectations", lambda *args: np.full(6, np.nan)),
        ("projection_step", lambda *args: 0.0),
    ],
)
def test_a_malformed_piece_stops_the_projection_method_saying_what_came_back(hook, answer):
    p = _problem(size=5, horizon=20)
    with pytest.raises(ValueError, match=r"expected a finite feature vector of shape \(6,\), got"):
        irl.apprenticeship_learning(p.next_state, p.features, p.demos, 0.99, **{hook: answer})


def test_maxent_with_the_librarys_passes_passed_in_learns_the_same_reward():
    p = _problem(n_demos=30, horizon=30)
    default = maxent.maxent_irl(p.next_state, p.features, p.demos, learning_rate=10.0, n_iter=50)
    hooked = maxent.maxent_irl(
        p.next_state,
        p.features,
        p.demos,
        learning_rate=10.0,
        n_iter=50,
        soft_value_iteration=maxent.soft_value_iteration,
        state_visitation=maxent.state_visitation,
    )
    assert np.array_equal(default.theta, hooked.theta) and np.array_equal(default.policy, hooked.policy)
    theta = np.linspace(-1.0, 1.0, p.features.shape[1])
    assert np.array_equal(
        maxent.maxent_gradient(theta, p.next_state, p.features, p.demos),
        maxent.maxent_gradient(theta, p.next_state, p.features, p.demos, state_visitation=maxent.state_visitation),
    )


@pytest.mark.parametrize(
    "hooks, match",
    [
        ({"soft_value_iteration": lambda ns, r, T: np.zeros((T, *ns.shape))}, r"policies .* shape \(4, 9, 4\), got"),
        ({"state_visitation": lambda ns, pol, start: np.zeros((len(pol), len(ns)))}, r"visitation .* \(5, 9\), got"),
        ({"state_visitation": lambda ns, pol, start: np.full((len(pol) + 1, len(ns)), np.inf)}, "finite"),
    ],
)
def test_a_malformed_pass_stops_maxent_saying_what_came_back(hooks, match):
    from rlcourse.apprenticeship.terrain import grid_transitions, random_terrain, terrain_features

    next_state, phi = grid_transitions(3), terrain_features(random_terrain(3, 0))
    demos = np.array([[0, 1, 4, 5, 8], [3, 4, 7, 8, 8]])
    with pytest.raises(ValueError, match=match):
        maxent.maxent_gradient(np.zeros(6), next_state, phi, demos, **hooks)


def test_q5_reference_converges_on_every_seed_with_the_quoted_margins():
    public = _public()
    runs = [public.apprenticeship_run(seed) for seed in range(20)]
    assert all(r["converged"] for r in runs)
    assert max(r["iterations"] for r in runs) <= 29 < public.APPRENTICE_MAX_ITER
    assert max(r["hull_distance"] for r in runs) < 1e-12 < public.HULL_TOL
    assert min(r["value_share"] for r in runs) > 0.9999 > public.VALUE_SHARE
    assert set(public.APPRENTICE_SEEDS) <= set(range(20))


def test_q6_reference_recovers_the_expert_on_every_seed_with_the_quoted_margins():
    public = _public()
    agreement = [public.maxent_run(seed)["agreement"] for seed in range(20)]
    assert min(agreement) >= 0.953 and min(agreement) >= public.AGREEMENT
    assert [round(agreement[s], 3) for s in public.MAXENT_SEEDS] == [0.98, 0.978, 1.0]


def test_q6_fails_on_a_forward_pass_without_the_policy_weights():
    """The learning check itself (not only q4's unit checks) rejects the catalogue's uniform-action visitation."""

    def uniform_actions(next_state, policies, start):
        return maxent.state_visitation(next_state, np.full_like(policies, 1 / policies.shape[2]), start)

    public = _public()
    assert min(public.maxent_run(seed, None, uniform_actions)["agreement"] for seed in public.MAXENT_SEEDS) < 0.95
