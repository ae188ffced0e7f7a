"""View cells: stored snapshots F_j of Gabor responses, compared with the current view after rotation.

A view is a feature array whose first axis is azimuth (the Gabor bank's locations around the
panorama). Turning the robot shifts that axis circularly, so two views of one place taken with
different gazes match after the best circular shift:

    s* = argmin_s ‖roll(F(t), s) − F_j‖,    d_j = ‖roll(F(t), s*) − F_j‖,

and the shift also tells the gaze: θ(t) = θ_j − s*·Δ (Δ = azimuth between neighbouring locations).
A view cell's activity is the Gaussian of that distance, φ_j = exp(−d_j² / 2σ²). During exploration
the robot stores a new view cell whenever fewer than ``min_active`` (lecture: 10) cells respond
strongly (φ_j > threshold). For a population, all shifts of all cells come from one FFT along the
azimuth axis: c_j(s) = Σ_a F_j(a)·F(a − s) = IDFT[DFT(F_j) · conj(DFT(F))].
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rlcourse.navigation.gabor import _one_blas_thread


def best_rotation(view: np.ndarray, stored: np.ndarray) -> tuple[int, float]:
    """Circular shift s (0 ≤ s < n, along axis 0) of ``view`` that best matches ``stored``, and ‖roll(view, s) − stored‖.

    Ties go to the smallest s.
    """
    view, stored = np.asarray(view, dtype=float), np.asarray(stored, dtype=float)
    n = view.shape[0]
    v, f = view.reshape(n, -1), stored.reshape(n, -1)
    source = (np.arange(n)[None, :] - np.arange(n)[:, None]) % n  # roll(v, s)[a] = v[a − s]
    squared = ((v[source] - f[None]) ** 2).sum(axis=(1, 2))  # (n_shifts,)
    shift = int(np.argmin(squared))
    return shift, float(np.sqrt(max(squared[shift], 0.0)))


def should_recruit(activities: np.ndarray, threshold: float, min_active: int) -> bool:
    """True when fewer than ``min_active`` cells have activity above ``threshold`` (the view is not recognised)."""
    return int(np.count_nonzero(np.asarray(activities) > threshold)) < min_active


def view_cell_activity(distance: np.ndarray, sigma: float) -> np.ndarray:
    """φ = exp(−d² / 2σ²) of the (aligned) distance d between the current and a stored view."""
    return np.exp(-(np.asarray(distance) ** 2) / (2 * sigma**2))


def signed_shift(shift: np.ndarray | int, n: int) -> np.ndarray:
    """A circular shift in [−n/2, n/2)."""
    return (np.asarray(shift) + n // 2) % n - n // 2


def normalize(features: np.ndarray) -> np.ndarray:
    """F / ‖F‖: a view's responses without its overall contrast (distances then lie in [0, 2])."""
    features = np.asarray(features, dtype=np.float32)
    return features / max(float(np.linalg.norm(features)), 1e-12)


class ViewCells:
    """An incrementally growing population of view cells.

    ``sigma``: width of φ; ``threshold`` and ``min_active``: the recruitment rule; ``align``: compare
    views after the best rotation (False: as they are — the ablation); ``azimuth_step``: radians between
    neighbouring azimuth samples, for the gaze estimate. ``rotation`` / ``recruit_rule``: functions with
    the signatures of :func:`best_rotation` / :func:`should_recruit` used instead of the FFT over all
    cells / the library rule (a student's functions, ex6: one ``rotation`` call per cell and view).
    """

    def __init__(
        self,
        sigma: float = 0.25,
        threshold: float = 0.5,
        min_active: int = 10,
        align: bool = True,
        azimuth_step: float = 2 * np.pi / 45,
        max_cells: int = 5000,
        rotation: Callable | None = None,
        recruit_rule: Callable | None = None,
    ):
        self.sigma, self.threshold, self.min_active, self.align = sigma, threshold, min_active, align
        self.azimuth_step, self.max_cells = azimuth_step, max_cells
        self.rotation, self.recruit_rule = rotation, recruit_rule
        self.stored: list[np.ndarray] = []  # F_j (n_azimuth, m)
        self.gazes: list[float] = []  # θ_j, the gaze when F_j was stored
        self.positions: list[np.ndarray] = []  # where F_j was stored (for plots only; the robot never uses it)
        self._spectra = None  # (n_freq, capacity, m) DFT of the stored views along azimuth
        self._norms2 = None  # (capacity,) ‖F_j‖²

    @property
    def n_cells(self) -> int:
        return len(self.stored)

    def recruit(self, features: np.ndarray, gaze: float = 0.0, position: np.ndarray | None = None) -> int:
        """Store ``features`` as a new view cell; returns its index."""
        features = np.asarray(features, dtype=np.float32)
        n_az = features.shape[0]
        flat = features.reshape(n_az, -1)
        spectrum = np.fft.rfft(flat, axis=0).astype(np.complex64)
        if self._spectra is None:
            self._spectra = np.zeros((spectrum.shape[0], 64, spectrum.shape[1]), np.complex64)
            self._norms2 = np.zeros(64, np.float32)
        if self.n_cells == self._spectra.shape[1]:  # grow by doubling
            self._spectra = np.concatenate([self._spectra, np.zeros_like(self._spectra)], axis=1)
            self._norms2 = np.concatenate([self._norms2, np.zeros_like(self._norms2)])
        j = self.n_cells
        self._spectra[:, j], self._norms2[j] = spectrum, float((flat**2).sum())
        self.stored.append(features)
        self.gazes.append(float(gaze))
        self.positions.append(None if position is None else np.asarray(position, dtype=float))
        return j

    def distances(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Aligned distances d_j (n_cells,) and best shifts s_j (n_cells,) of the current view to every cell."""
        if self.n_cells == 0:
            return np.zeros(0), np.zeros(0, dtype=int)
        if self.align and self.rotation is not None:
            with _one_blas_thread():
                pairs = [self.rotation(features, stored) for stored in self.stored]
            return np.array([float(d) for _, d in pairs]), np.array([int(s) for s, _ in pairs], dtype=int)
        flat = np.asarray(features, dtype=np.float32).reshape(features.shape[0], -1)
        n_az = flat.shape[0]
        if self.align:
            spectrum = np.conj(np.fft.rfft(flat, axis=0)).astype(np.complex64)  # (n_freq, m)
            with _one_blas_thread():  # per frequency: (J, m) @ (m,)
                cross = np.matmul(self._spectra[:, : self.n_cells], spectrum[:, :, None])[..., 0]  # (n_freq, J)
            correlation = np.fft.irfft(cross, n=n_az, axis=0).T  # c_j(s), (n_cells, n_az)
        else:
            correlation = np.einsum("ak,jak->j", flat, np.asarray(self.stored).reshape(self.n_cells, n_az, -1))[:, None]
        squared = (flat**2).sum() + self._norms2[: self.n_cells, None] - 2 * correlation
        shift = np.argmin(squared, axis=1)
        best = np.take_along_axis(squared, shift[:, None], axis=1)[:, 0]
        return np.sqrt(np.maximum(best, 0.0)), shift

    def activities(self, features: np.ndarray) -> np.ndarray:
        """φ_j = exp(−d_j² / 2σ²) for every cell."""
        return view_cell_activity(self.distances(features)[0], self.sigma)

    def gaze_estimate(self, features: np.ndarray) -> float:
        """Gaze from the best-matching cells: circular mean of θ_j − s_j·Δ weighted by φ_j (radians)."""
        distance, shift = self.distances(features)
        phi = view_cell_activity(distance, self.sigma)
        n_az = self.stored[0].shape[0]
        angles = np.asarray(self.gazes) - signed_shift(shift, n_az) * self.azimuth_step
        return float(np.angle(np.sum(phi * np.exp(1j * angles))) % (2 * np.pi))

    def observe(
        self, features: np.ndarray, gaze: float = 0.0, position: np.ndarray | None = None, learn: bool = True
    ) -> np.ndarray:
        """Activities of the population for ``features``; recruits a new cell first if the view is not recognised."""
        phi = self.activities(features)
        recruit_rule = self.recruit_rule or should_recruit
        if learn and self.n_cells < self.max_cells and recruit_rule(phi, self.threshold, self.min_active):
            self.recruit(features, gaze, position)
            phi = np.append(phi, 1.0)
        return phi
