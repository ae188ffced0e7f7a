"""Lecture 01's cost-to-go panels compare models by height: they share one z scale (3D) or colour scale (2D)."""

import numpy as np

from rlcourse.input_space import features as F
from rlcourse.input_space import mountain_car as mc
from rlcourse.input_space import plots


def test_cost_to_go_panels_share_one_scale():
    fmap = F.FeatureMap.grid(mc.LOW, mc.HIGH, 2, 0.8)
    table = fmap.__class__(fmap.centers, fmap.widths, "tabular")
    shallow, deep = -np.ones((3, fmap.n_features)), -np.full((3, fmap.n_features), 100.0)
    models = {"shallow": (shallow, table), "deep": (deep, table)}
    fig = plots.plot_cost_to_go(models, mc.LOW, mc.HIGH, resolution=8)
    assert len({ax.get_zlim() for ax in fig.axes}) == 1 and fig.axes[0].get_zlim()[1] >= 100
    assert fig.axes[0].zaxis.get_rotate_label("steps") is False  # the z label stands upright, not turned by mplot3d
    flat = plots.plot_cost_to_go(models, mc.LOW, mc.HIGH, resolution=8, three_d=False)
    meshes = [ax.collections[0] for ax in flat.axes if ax.get_title()]  # the panels, not their colour bars
    assert len({(m.norm.vmin, m.norm.vmax) for m in meshes}) == 1
