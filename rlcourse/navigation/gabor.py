"""Gabor filter bank of lecture example 2: complex (cosine/sine pair) filters, amplitude only.

A complex Gabor kernel of wavelength λ, orientation θ and envelope width σ (x = column, y = row
offset from the kernel centre):

    g(x, y) = 1/(2πσ²) · exp(−(x² + y²) / 2σ²) · exp(i·2π x'/λ),   x' = x cos θ + y sin θ.

Its real part is the cosine filter, its imaginary part the sine filter; the response at a location
is r = Σ_{u,v} I(row + v, column + u) g(u, v), and only the amplitude |r| is kept (the phase, which
changes with a small shift of the view, is dropped). Flipping or conjugating g leaves |r| unchanged.

Columns wrap around (the panorama is circular); rows are clamped at the image border.
The lecture's robot samples filters of several frequencies and orientations at 45 locations, ≈ 9 000
responses: :func:`default_bank` has 45 azimuths on the horizon × 10 wavelengths × 20 orientations = 9 000.
:class:`GaborBank` precomputes the patch indices and the kernel matrix, so that one view's responses
are one gather and one matrix product.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from threadpoolctl import ThreadpoolController

_CONTROLLER: ThreadpoolController | None = None


def _one_blas_thread():
    """Context limiting BLAS to one thread (the controller is built once: it inspects loaded libraries)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")


def gabor_kernel(size: int, wavelength: float, orientation: float, sigma: float) -> np.ndarray:
    """Complex Gabor kernel (size, size): 1/(2πσ²) exp(−(x²+y²)/2σ²) exp(i 2π (x cos θ + y sin θ)/λ)."""
    offset = np.arange(size) - (size - 1) / 2
    y, x = np.meshgrid(offset, offset, indexing="ij")  # rows, columns
    rotated = x * np.cos(orientation) + y * np.sin(orientation)
    envelope = np.exp(-(x**2 + y**2) / (2 * sigma**2)) / (2 * np.pi * sigma**2)
    return envelope * np.exp(1j * 2 * np.pi * rotated / wavelength)


def patch_indices(shape: tuple[int, int], locations: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices (n_locations, size, size) of the patch centred on each location."""
    half = (size - 1) // 2
    offset = np.arange(size) - half
    rows = np.clip(locations[:, 0, None, None] + offset[None, :, None], 0, shape[0] - 1)
    cols = (locations[:, 1, None, None] + offset[None, None, :]) % shape[1]
    return np.broadcast_to(rows, (len(locations), size, size)), np.broadcast_to(cols, (len(locations), size, size))


def gabor_amplitudes(image: np.ndarray, kernels: np.ndarray, locations: np.ndarray) -> np.ndarray:
    """|Σ I(row+v, col+u) g_k(u, v)| for every location (row, column) and kernel: (n_locations, n_kernels).

    ``kernels`` is (n_kernels, size, size) complex (or one kernel (size, size)); columns wrap, rows clamp.
    """
    kernels = np.asarray(kernels)
    kernels = kernels[None] if kernels.ndim == 2 else kernels
    locations = np.asarray(locations, dtype=int).reshape(-1, 2)
    rows, cols = patch_indices(image.shape, locations, kernels.shape[-1])
    patches = np.asarray(image, dtype=float)[rows, cols].reshape(len(locations), -1)
    return np.abs(patches @ kernels.reshape(len(kernels), -1).T)


@dataclass
class GaborBank:
    """Kernels at fixed sample locations, precomputed for one matrix product per view.

    ``responses(image)`` → (n_locations, n_kernels) amplitudes; with locations ordered by azimuth
    the first axis is azimuth, as :func:`rlcourse.navigation.view_cells.best_rotation` expects.
    ``amplitudes``: a function with the signature of :func:`gabor_amplitudes` used instead of the
    precomputed product (a student's function, ex6); None: the fast product.
    """

    kernels: np.ndarray  # (n_kernels, size, size) complex
    locations: np.ndarray  # (n_locations, 2) (row, column)
    image_shape: tuple[int, int]
    amplitudes: Callable | None = None

    def __post_init__(self):
        size = self.kernels.shape[-1]
        self.locations = np.asarray(self.locations, dtype=int)
        rows, cols = patch_indices(self.image_shape, self.locations, size)
        self._flat_index = (rows * self.image_shape[1] + cols).reshape(len(self.locations), -1)
        flat = self.kernels.reshape(len(self.kernels), -1)
        # cosine and sine halves side by side in one real float32 matrix: one sgemm per view
        self._matrix = np.ascontiguousarray(np.concatenate([flat.real, flat.imag]).T, dtype=np.float32)

    @property
    def n_kernels(self) -> int:
        return len(self.kernels)

    @property
    def n_responses(self) -> int:
        return len(self.locations) * len(self.kernels)

    def responses(self, image: np.ndarray) -> np.ndarray:
        """Amplitudes (n_locations, n_kernels), float32 — the same numbers as :func:`gabor_amplitudes`."""
        if self.amplitudes is not None:
            with _one_blas_thread():
                return np.asarray(self.amplitudes(image, self.kernels, self.locations), dtype=np.float32)
        patches = np.asarray(image, dtype=np.float32).ravel()[self._flat_index]
        with _one_blas_thread():  # a small product: BLAS threads only fight (measured 9 ms vs 0.2 ms)
            pair = patches @ self._matrix
        n = self.n_kernels
        return np.sqrt(pair[:, :n] ** 2 + pair[:, n:] ** 2)


def make_kernels(
    size: int, wavelengths, n_orientations: int, sigma_per_wavelength: float = 0.56, kernel: Callable | None = None
) -> np.ndarray:
    """All (wavelength, orientation) kernels, orientations θ = π k / n_orientations; σ = c·λ, at most size/4.

    ``kernel``: a function with the signature of :func:`gabor_kernel` to build them with (None: that one).
    """
    kernel = kernel or gabor_kernel
    kernels = [
        np.asarray(
            kernel(size, lam, np.pi * k / n_orientations, min(sigma_per_wavelength * lam, size / 4)), dtype=complex
        )
        for lam in wavelengths
        for k in range(n_orientations)
    ]
    return np.stack(kernels)


def default_bank(
    image_shape: tuple[int, int] = (32, 360),
    n_locations: int = 45,
    n_wavelengths: int = 10,
    n_orientations: int = 20,
    size: int = 17,
    min_wavelength: float = 3.0,
    max_wavelength: float = 16.0,
    kernel: Callable | None = None,
    amplitudes: Callable | None = None,
) -> GaborBank:
    """The lecture-sized bank: ``n_locations`` azimuths on the horizon row × wavelengths × orientations.

    Defaults: 45 × 10 × 20 = 9 000 responses (the lecture's ≈ 9 000 filters at 45 locations).
    ``kernel`` / ``amplitudes``: functions replacing :func:`gabor_kernel` / :func:`gabor_amplitudes` (ex6).
    """
    wavelengths = np.geomspace(min_wavelength, max_wavelength, n_wavelengths)
    height, width = image_shape
    columns = np.round(np.arange(n_locations) * width / n_locations).astype(int)
    locations = np.stack([np.full(n_locations, height // 2), columns], axis=1)
    return GaborBank(make_kernels(size, wavelengths, n_orientations, kernel=kernel), locations, image_shape, amplitudes)
