"""View cells (rotation alignment, recruitment) and the ring of 120 action cells."""

import numpy as np
import pytest

from rlcourse.navigation import action_cells as ac
from rlcourse.navigation import view_cells as vc
from rlcourse.navigation.arena import load_layout
from rlcourse.navigation.camera import panoramic_view
from rlcourse.navigation.gabor import default_bank


def test_best_rotation_recovers_a_circular_shift():
    rng = np.random.default_rng(0)
    stored = rng.random((45, 7))
    for s in (0, 1, 17, 44):
        view = np.roll(stored, -s, axis=0)  # so roll(view, s) == stored
        shift, distance = vc.best_rotation(view, stored)
        assert shift == s and distance == pytest.approx(0.0, abs=1e-12)
    noisy = np.roll(stored, -5, axis=0) + 0.01 * rng.standard_normal(stored.shape)
    shift, distance = vc.best_rotation(noisy, stored)
    assert shift == 5
    assert distance == pytest.approx(np.linalg.norm(np.roll(noisy, 5, axis=0) - stored))


def test_best_rotation_keeps_extra_axes():
    rng = np.random.default_rng(1)
    stored = rng.random((12, 3, 4))
    assert vc.best_rotation(np.roll(stored, 3, axis=0), stored)[0] == 9


def test_should_recruit_counts_strong_responses():
    activities = np.array([0.9] * 9 + [0.1] * 20)
    assert vc.should_recruit(activities, threshold=0.5, min_active=10)
    assert not vc.should_recruit(np.append(activities, 0.8), threshold=0.5, min_active=10)
    assert not vc.should_recruit(np.append(activities, 0.5), threshold=0.49, min_active=10)
    assert vc.should_recruit(np.zeros(0), 0.5, 10)


def test_population_distances_match_best_rotation_and_give_the_gaze():
    bank, layout = default_bank(), load_layout("empty")
    views = lambda p, h: vc.normalize(bank.responses(panoramic_view(layout, np.asarray(p, float), h)))
    cells = vc.ViewCells(azimuth_step=2 * np.pi / 45)
    for p, h in [([20, 20], 0.0), ([60, 40], 2.0), ([40, 10], 4.0)]:
        cells.recruit(views(p, h), gaze=h, position=np.asarray(p, float))
    current = views([21, 20], 0.0 + np.deg2rad(48))
    distance, shift = cells.distances(current)
    for j, stored in enumerate(cells.stored):
        s, d = vc.best_rotation(current, stored)
        assert shift[j] == s and distance[j] == pytest.approx(d, rel=1e-4, abs=1e-5)
    assert np.argmin(distance) == 0
    assert cells.gaze_estimate(current) == pytest.approx(np.deg2rad(48), abs=np.deg2rad(9))
    unaligned = vc.ViewCells(align=False)
    unaligned.recruit(cells.stored[0])
    assert unaligned.distances(current)[0][0] == pytest.approx(np.linalg.norm(current - cells.stored[0]), rel=1e-4)
    assert unaligned.distances(current)[0][0] > 2 * distance[0]


def test_recruitment_until_min_active_cells_respond():
    rng = np.random.default_rng(2)
    base = rng.random((45, 4)).astype(np.float32)
    cells = vc.ViewCells(sigma=1.0, threshold=0.5, min_active=3)
    for _ in range(5):
        cells.observe(base)
    assert cells.n_cells == 3  # the 4th look finds 3 strong responses
    phi = cells.observe(base + 5.0)  # a new view: recruits
    assert cells.n_cells == 4 and phi[-1] == pytest.approx(1.0)
    np.testing.assert_allclose(vc.view_cell_activity(np.array([0.0, 1.0]), 1.0), [1.0, np.exp(-0.5)])


def test_ring_distance_wraps():
    assert ac.ring_distance(0, 119) == 1 and ac.ring_distance(3, 117) == 6 and ac.ring_distance(10, 70) == 60
    np.testing.assert_array_equal(ac.ring_distance(np.arange(120), 0)[[0, 1, 60, 119]], [0, 1, 60, 1])


def test_ring_update_gaussian_in_ring_distance():
    weights = np.zeros((120, 3))
    activity = np.array([1.0, 0.5, 0.0])
    new = ac.ring_update(weights, activity, action=118, delta=2.0, alpha=0.1, width=3.0)
    assert weights.sum() == 0  # returns new weights
    np.testing.assert_allclose(new[118], [0.2, 0.1, 0.0])
    np.testing.assert_allclose(new[1, 0], 0.2 * np.exp(-9 / 18))  # 118 → 1 is 3 steps across 0
    np.testing.assert_allclose(new[115, 0], 0.2 * np.exp(-9 / 18))
    assert new[58, 0] < 1e-80
    only = ac.ring_update(weights, activity, action=5, delta=1.0, alpha=1.0, width=0.0)
    assert np.count_nonzero(only) == 2 and only[5, 0] == 1.0


def test_ring_factor_neighbours_learn_at_a_reduced_rate():
    g = ac.ring_factor(0, 120, width=3.0, neighbours=0.5)
    assert g[0] == 1.0 and g[1] == pytest.approx(0.5 * np.exp(-1 / 18)) and g[119] == g[1]
    np.testing.assert_array_equal(ac.ring_factor(4, 120, 0.0, 0.5), np.eye(120)[4])


def test_sarsa_lambda_step_equals_ring_update_without_traces():
    cells = ac.ActionCells(alpha=0.5, gamma=0.9, lam=0.0, width=4.0)
    phi, phi_next = np.array([1.0, 0.2]), np.array([0.1, 0.9])
    cells.weights = np.random.default_rng(4).random((120, 2))
    before = cells.weights.copy()
    delta = cells.learn(phi, 10, 0.0, phi_next, 20)
    assert delta == pytest.approx(0.9 * before[20] @ phi_next - before[10] @ phi)
    np.testing.assert_allclose(cells.weights, ac.ring_update(before, phi, 10, delta, 0.5, 4.0))


def test_traces_carry_the_goal_reward_back():
    cells = ac.ActionCells(alpha=1.0, gamma=0.9, lam=0.8, width=0.0)
    phis = np.eye(3)
    cells.learn(phis[0], 0, 0.0, phis[1], 1)
    cells.learn(phis[1], 1, 0.0, phis[2], 2)
    cells.learn(phis[2], 2, 1.0, None, None)  # reward at the goal, terminal
    np.testing.assert_allclose([cells.weights[2, 2], cells.weights[1, 1], cells.weights[0, 0]], [1.0, 0.72, 0.72**2])
    assert not cells.traces.any()  # traces cleared at the end of a trial


def test_replacing_traces_do_not_pile_up():
    phi = np.array([1.0, 0.5])
    for trace, expected in (("accumulating", 0.5 * 0.8 + 1.0), ("replacing", 1.0)):
        cells = ac.ActionCells(alpha=0.0, gamma=0.5, lam=0.8, width=0.0, trace=trace)
        cells.learn(phi, 3, 0.0, phi, 3)
        cells.learn(phi, 3, 0.0, phi, 3)
        assert cells.traces[3, 0] == pytest.approx(expected)


def test_watkins_q_cuts_traces_after_exploration():
    cells = ac.ActionCells(alpha=0.1, method="q", width=0.0)
    cells.weights = np.zeros((120, 1))
    cells.weights[5, 0] = 1.0
    cells.learn(np.ones(1), 3, 0.0, np.ones(1), 4)  # next action 4 is not greedy (5 is)
    assert not cells.traces.any()
