"""RBF features, their normalised version and the tabular (sharp) limit."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.input_space.features import (
    FeatureMap,
    normalized_rbf_features,
    rbf_features,
    rbf_grid,
    tabular_features,
)

LOW, HIGH = np.array([-1.2, -0.07]), np.array([0.6, 0.07])


def test_rbf_known_values():
    centers = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    widths = np.array([1.0, 2.0])
    phi = rbf_features(np.array([1.0, 2.0]), centers, widths)
    # u = (1/1)² + (2/2)² = 2 ; (0)² + (1)² = 1 ; 0
    np.testing.assert_allclose(phi, [np.exp(-1.0), np.exp(-0.5), 1.0], rtol=1e-15)


def test_rbf_shapes_and_batch_equals_loop():
    rng = np.random.default_rng(0)
    centers, widths = rbf_grid(LOW, HIGH, (4, 5), 0.7)
    states = rng.uniform(LOW, HIGH, size=(7, 2))
    batch = rbf_features(states, centers, widths)
    assert batch.shape == (7, 20)
    assert rbf_features(states[0], centers, widths).shape == (20,)
    loop = np.array([[np.exp(-0.5 * np.sum(((s - c) / widths) ** 2)) for c in centers] for s in states])
    np.testing.assert_allclose(batch, loop, rtol=1e-13)


def test_rbf_is_one_at_centre_and_per_dimension_widths_matter():
    centers, widths = rbf_grid(LOW, HIGH, 3, 1.0)
    np.testing.assert_allclose(np.diag(rbf_features(centers, centers, widths)), 1.0)
    # one σ away along velocity gives exp(-1/2): the velocity width is 0.14/3, not the position one
    s = centers[4] + np.array([0.0, widths[1]])
    assert rbf_features(s, centers, widths)[4] == pytest.approx(np.exp(-0.5))


def test_rbf_grid_centres_are_cell_middles():
    centers, widths = rbf_grid(LOW, HIGH, 3, 0.5)
    assert centers.shape == (9, 2)
    np.testing.assert_allclose(np.unique(centers[:, 0]), [-0.9, -0.3, 0.3])
    np.testing.assert_allclose(np.unique(centers[:, 1]), [-0.07 + 0.14 / 6, 0.0, 0.07 - 0.14 / 6], atol=1e-15)
    np.testing.assert_allclose(widths, 0.5 * (HIGH - LOW) / 3)
    np.testing.assert_allclose(centers[1], [-0.9, 0.0])  # last dimension varies fastest


def test_normalized_sums_to_one_and_is_rbf_over_sum():
    rng = np.random.default_rng(1)
    centers, widths = rbf_grid(LOW, HIGH, 6, 0.8)
    states = rng.uniform(LOW, HIGH, size=(50, 2))
    phi = normalized_rbf_features(states, centers, widths)
    np.testing.assert_allclose(phi.sum(axis=1), 1.0)
    raw = rbf_features(states, centers, widths)
    np.testing.assert_allclose(phi, raw / raw.sum(axis=1, keepdims=True), rtol=1e-12)


def test_tabular_is_the_three_by_three_table():
    centers, widths = rbf_grid(LOW, HIGH, 3, 1.0)
    # position cells [-1.2,-0.6), [-0.6,0), [0,0.6]; velocity cells of width 0.14/3
    states = np.array([[-1.0, -0.06], [-0.5, 0.0], [0.5, 0.06], [0.1, -0.01]])
    phi = tabular_features(states, centers, widths)
    assert phi.shape == (4, 9)
    np.testing.assert_array_equal(phi.sum(axis=1), 1.0)
    np.testing.assert_array_equal(phi.argmax(axis=1), [0 * 3 + 0, 1 * 3 + 1, 2 * 3 + 2, 2 * 3 + 1])


def test_sharp_limit_of_normalized_rbf_is_tabular():
    """Lecture claim (1): sharper, non-overlapping basis functions turn into a table."""
    rng = np.random.default_rng(2)
    centers, widths = rbf_grid(LOW, HIGH, 3, 1.0)
    states = rng.uniform(LOW, HIGH, size=(200, 2))
    table = tabular_features(states, centers, widths)
    errors = [np.abs(normalized_rbf_features(states, centers, widths * s) - table).max() for s in (1.0, 0.1, 0.01)]
    assert errors[0] > 0.3 and errors[-1] < 1e-6 and errors[0] > errors[1] > errors[2]


def test_feature_map():
    fmap = FeatureMap.grid(LOW, HIGH, 5, 0.6, kind="normalized")
    assert fmap.n_features == 25
    s = np.array([-0.5, 0.01])
    np.testing.assert_allclose(fmap(s), normalized_rbf_features(s, fmap.centers, fmap.widths))
    assert FeatureMap(fmap.centers, fmap.widths, "tabular")(s).sum() == 1.0


@pytest.mark.parametrize("n_per_dim", [3, (4, 7), 20])
def test_feature_map_fast_paths_equal_the_reference_functions(n_per_dim):
    rng = np.random.default_rng(3)
    states = rng.uniform(LOW, HIGH, size=(500, 2))
    rbf = FeatureMap.grid(LOW, HIGH, n_per_dim, 0.8)
    np.testing.assert_allclose(rbf(states), rbf_features(states, rbf.centers, rbf.widths), rtol=1e-12, atol=1e-15)
    table = FeatureMap.grid(LOW, HIGH, n_per_dim, kind="tabular")
    np.testing.assert_array_equal(table(states), tabular_features(states, table.centers, table.widths))
    assert rbf(states[0]).shape == table(states[0]).shape == (rbf.n_features,)


def test_multigrid_concatenates_grids_with_their_own_widths():
    fmap = FeatureMap.multigrid(LOW, HIGH, ((3, 1.0), (5, 0.5)))
    assert fmap.n_features == 9 + 25 and fmap.widths.shape == (34, 2)
    c3, w3 = rbf_grid(LOW, HIGH, 3, 1.0)
    c5, w5 = rbf_grid(LOW, HIGH, 5, 0.5)
    states = np.random.default_rng(4).uniform(LOW, HIGH, size=(50, 2))
    expected = np.concatenate([rbf_features(states, c3, w3), rbf_features(states, c5, w5)], axis=1)
    np.testing.assert_allclose(fmap(states), expected, rtol=1e-13)
    np.testing.assert_allclose(rbf_features(states, fmap.centers, fmap.widths), expected, rtol=1e-13)


def test_separable_rbf_in_three_dimensions():
    fmap = FeatureMap.grid(np.zeros(3), np.ones(3), (2, 3, 4), 0.7)
    states = np.random.default_rng(5).random((20, 3))
    np.testing.assert_allclose(fmap(states), rbf_features(states, fmap.centers, fmap.widths), rtol=1e-13)
