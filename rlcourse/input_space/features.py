"""Features of a continuous state: Gaussian radial basis functions (RBF) on a grid, and their sharp limit.

Lecture 3, part 1: instead of a table with one entry per (discretised) state, model each action's
Q-values as a smooth function of the continuous state s,

    Q(s, a) = Σ_j w_aj φ_j(s),     φ_j(s) = φ(s − s_j),

with basis functions φ_j centred on points s_j of the state space. This module builds the φ's:

* :func:`rbf_features` — Gaussian RBF, φ_j(s) = exp(−½ Σ_d ((s_d − c_jd)/σ_d)²)  (the exercise's q1);
* :func:`normalized_rbf_features` — the same divided by their sum, so that Σ_j φ_j(s) = 1;
* :func:`tabular_features` — one-hot of the nearest centre: the limit σ → 0 of the normalised RBF,
  i.e. a table (a 3×3 grid of centres is the lecture's 3×3 discretisation of Mountain Car);
* :func:`rbf_grid` — centres on the cells of an n_1 × … × n_d grid over a box, widths ∝ cell size;
* :class:`FeatureMap` — the three above as one callable ``phi(states)`` for agents and plots, on one
  grid or on several grids of different resolution (:meth:`FeatureMap.multigrid`).

Shapes: ``states`` (d,) or (N, d); ``centers`` (J, d); ``widths`` (d,); features (J,) or (N, J).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

FeatureKind = Literal["rbf", "normalized", "tabular"]


def _scaled_sq_distances(states: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """u_j(s) = Σ_d ((s_d − c_jd)/σ_d)², shape (..., J): each dimension measured in its own width."""
    z = (np.asarray(states, dtype=float)[..., None, :] - centers) / widths
    return np.einsum("...jd,...jd->...j", z, z)


def rbf_features(states: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Gaussian radial basis functions  φ_j(s) = exp(−½ Σ_d ((s_d − c_jd)/σ_d)²).

    Args:
        states: one state (d,) or a batch (N, d).
        centers: the centres s_j, shape (J, d).
        widths: one width σ_d per state dimension, shape (d,) — position and velocity of Mountain Car
            live on very different scales, so each dimension needs its own width. (The library also
            accepts (J, d), one row per centre, for several grids at once.)

    Returns:
        φ(s) of shape (J,) for one state, (N, J) for a batch. φ_j = 1 at its centre.
    """
    centers = np.asarray(centers, dtype=float)
    widths = np.asarray(widths, dtype=float)
    return np.exp(-0.5 * _scaled_sq_distances(states, centers, widths))


def normalized_rbf_features(states: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Normalised RBF  φ̃_j(s) = φ_j(s) / Σ_k φ_k(s), so that Σ_j φ̃_j(s) = 1 everywhere.

    Computed as a softmax of −u/2 (u the scaled squared distances): stable even for widths so small
    that every plain φ_j underflows to 0. As σ → 0 it becomes :func:`tabular_features`.
    """
    centers = np.asarray(centers, dtype=float)
    widths = np.asarray(widths, dtype=float)
    u = _scaled_sq_distances(states, centers, widths)
    e = np.exp(-0.5 * (u - u.min(axis=-1, keepdims=True)))  # shift by the nearest centre: no 0/0
    return e / e.sum(axis=-1, keepdims=True)


def tabular_features(states: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """One-hot of the nearest centre (distance scaled per dimension by σ_d): a table lookup.

    φ_j(s) = 1 if j = argmin_k Σ_d ((s_d − c_kd)/σ_d)², else 0 — the sharp, non-overlapping limit of
    the (normalised) RBF. With centres from :func:`rbf_grid` the cells are the grid's equal boxes.
    """
    centers = np.asarray(centers, dtype=float)
    widths = np.asarray(widths, dtype=float)
    u = _scaled_sq_distances(states, centers, widths)
    return (np.arange(len(centers)) == u.argmin(axis=-1)[..., None]).astype(float)


def rbf_grid(
    low: np.ndarray, high: np.ndarray, n_per_dim: int | tuple[int, ...], width_scale: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Centres at the middles of an n_1 × … × n_d grid of equal cells over the box [low, high].

    c_d ∈ {low_d + (i + ½) Δ_d : i = 0 … n_d − 1},  Δ_d = (high_d − low_d)/n_d,  σ_d = width_scale · Δ_d.

    Args:
        low, high: corners of the box (d,), e.g. Mountain Car's observation bounds.
        n_per_dim: number of centres per dimension (an int for all, or one per dimension).
        width_scale: σ in units of the cell size; small → sharp, table-like; ~1 → smooth, overlapping.

    Returns:
        centers (J, d) with J = Π n_d, the last dimension varying fastest; widths (d,).
    """
    low = np.asarray(low, dtype=float)
    high = np.asarray(high, dtype=float)
    n = np.broadcast_to(np.asarray(n_per_dim, dtype=int), low.shape)
    cell = (high - low) / n
    axes = [lo + (np.arange(k) + 0.5) * c for lo, k, c in zip(low, n, cell)]
    centers = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(low))
    return centers, width_scale * cell


_FEATURES = {"rbf": rbf_features, "normalized": normalized_rbf_features, "tabular": tabular_features}


@dataclass(frozen=True)
class _SeparablePlan:
    """How to evaluate Gaussian RBFs on grids as products of 1-D Gaussians, prepared once.

    φ_j(s) = Π_d exp(−½((s_d − c_jd)/σ_d)²): per state, Σ_d (points on axis d) exponentials instead of J,
    then one outer product per grid (same values as :func:`rbf_features` up to rounding).
    """

    axes: tuple[np.ndarray, ...]  # per dimension d: the axis points of all grids, concatenated
    inv_widths: tuple[np.ndarray, ...]  # per dimension d: 1/σ_d of the grid each point belongs to
    blocks: tuple[tuple[tuple[slice, ...], int, int], ...]  # per grid: slices into axes[d], first column, J

    @classmethod
    def from_grids(cls, grids: list[tuple[np.ndarray, np.ndarray]]) -> _SeparablePlan:
        """``grids``: (centers, widths (d,)) of each grid, centres as made by :func:`rbf_grid`."""
        dims = grids[0][0].shape[1]
        axes = [[np.unique(c[:, d]) for d in range(dims)] for c, _ in grids]
        blocks, offsets, start = [], [0] * dims, 0
        for grid_axes, (c, _) in zip(axes, grids):
            blocks.append((tuple(slice(o, o + len(a)) for o, a in zip(offsets, grid_axes)), start, len(c)))
            offsets = [o + len(a) for o, a in zip(offsets, grid_axes)]
            start += len(c)
        return cls(
            axes=tuple(np.concatenate([a[d] for a in axes]) for d in range(dims)),
            inv_widths=tuple(
                np.concatenate([np.full(len(a[d]), 1.0 / w[d]) for a, (_, w) in zip(axes, grids)]) for d in range(dims)
            ),
            blocks=tuple(blocks),
        )

    def __call__(self, states: np.ndarray) -> np.ndarray:
        states = np.atleast_2d(np.asarray(states, dtype=float))
        n = len(states)
        g = [
            np.exp(-0.5 * np.square((states[:, d, None] - axis) * inv))
            for d, (axis, inv) in enumerate(zip(self.axes, self.inv_widths))
        ]
        out = np.empty((n, self.blocks[-1][1] + self.blocks[-1][2]))
        for slices, start, size in self.blocks:
            parts = [g[d][:, sl] for d, sl in enumerate(slices)]
            phi = parts[0]
            for part in parts[1:-1]:
                phi = (phi[:, :, None] * part[:, None, :]).reshape(n, -1)  # last dimension fastest
            block = out[:, start : start + size]
            if len(parts) == 1:
                block[:] = phi
            else:  # the last outer product goes straight into the output block
                np.multiply(phi[:, :, None], parts[-1][:, None, :], out=block.reshape(n, -1, parts[-1].shape[1]))
        return out

    def one_hot(self, states: np.ndarray) -> np.ndarray:
        """:func:`tabular_features` on ONE grid: the nearest centre, found per dimension (cell index)."""
        ((slices, _, size),) = self.blocks
        states = np.atleast_2d(np.asarray(states, dtype=float))
        index = np.zeros(len(states), dtype=int)
        for d, sl in enumerate(slices):
            axis = self.axes[d][sl]
            index = index * len(axis) + np.abs(states[:, d, None] - axis).argmin(axis=1)  # last dimension fastest
        return (np.arange(size) == index[:, None]).astype(float)


@dataclass(frozen=True)
class FeatureMap:
    """φ(s) as one callable: ``kind`` ∈ {"rbf", "normalized", "tabular"} over fixed centres and widths.

    ``widths`` is (d,) for one width per dimension, or (J, d) for one per centre (several grids).
    Built with :meth:`grid` or :meth:`multigrid`, plain RBFs are evaluated separably (fast, same values).
    """

    centers: np.ndarray
    widths: np.ndarray
    kind: FeatureKind = "rbf"
    plan: _SeparablePlan | None = field(default=None, repr=False, compare=False)

    @classmethod
    def grid(
        cls,
        low: np.ndarray,
        high: np.ndarray,
        n_per_dim: int | tuple[int, ...],
        width_scale: float = 1.0,
        kind: FeatureKind = "rbf",
    ) -> FeatureMap:
        """Features on the :func:`rbf_grid` of the box [low, high]."""
        centers, widths = rbf_grid(low, high, n_per_dim, width_scale)
        return cls(centers, widths, kind, plan=_SeparablePlan.from_grids([(centers, widths)]))

    @classmethod
    def multigrid(
        cls,
        low: np.ndarray,
        high: np.ndarray,
        grids: tuple[tuple[int | tuple[int, ...], float], ...],
        kind: FeatureKind = "rbf",
    ) -> FeatureMap:
        """Several :func:`rbf_grid` s over the same box, concatenated: ``grids`` = ((n_per_dim, width_scale), …).

        A coarse grid generalises far (fast early learning), a fine one resolves detail (a good final
        policy) — the RBF analogue of the several offset tilings of tile coding.
        """
        parts = [rbf_grid(low, high, n, scale) for n, scale in grids]
        centers = np.concatenate([c for c, _ in parts])
        widths = np.concatenate([np.broadcast_to(w, c.shape) for c, w in parts])
        return cls(centers, widths, kind, plan=_SeparablePlan.from_grids(parts))

    @property
    def n_features(self) -> int:
        return len(self.centers)

    def __call__(self, states: np.ndarray) -> np.ndarray:
        if self.plan is not None and (self.kind == "rbf" or (self.kind == "tabular" and len(self.plan.blocks) == 1)):
            phi = self.plan(states) if self.kind == "rbf" else self.plan.one_hot(states)
            return phi[0] if np.ndim(states) == 1 else phi
        return _FEATURES[self.kind](states, self.centers, self.widths)
